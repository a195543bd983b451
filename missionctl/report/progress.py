"""A progress callback that shows a rich bar on stderr, only once a job has run for a second."""

from __future__ import annotations

import time
from typing import Any

__all__ = ["DelayedProgress"]


class DelayedProgress:
    """Call it as ``progress(stage, fraction)``; short jobs never draw anything."""

    def __init__(self, *, delay_s: float = 1.0) -> None:
        self._delay_s = delay_s
        self._t0 = time.monotonic()
        self._progress: Any = None
        self._task: Any = None

    def __call__(self, stage: str, fraction: float) -> None:
        if self._progress is None:
            if time.monotonic() - self._t0 < self._delay_s:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            from missionctl.report.console import PrintableConsole

            self._progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TimeElapsedColumn(),
                console=PrintableConsole(stderr=True),
                transient=True,
            )
            self._progress.start()
            self._task = self._progress.add_task(stage, total=1.0)
        self._progress.update(self._task, description=stage, completed=fraction)

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()

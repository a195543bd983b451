"""The console with 50 agents and 1,000 tasks in a real browser: the frame time measured.

The fleet is :class:`benchmarks.console_frames.SyntheticFleet` behind the real API on a real
uvicorn (the auction at that size is ``benchmarks/service_load.py``'s business). The figures
are printed, and recorded with a same-run reference by ``benchmarks/console_frames.py`` in
``benchmarks/README.md``; this test asserts what the page did, not how fast.
"""

from __future__ import annotations

import json
from typing import Any

from benchmarks.console_frames import measure, scale_map, served_fleet


def test_the_console_follows_50_agents_and_1000_tasks_and_measures_its_frames(page: Any) -> None:
    with served_fleet(scale_map(), agents=50, tasks=1000) as url:
        # Measured for 2 s, or until it has drawn 10 frames on a loaded machine: what the page
        # does is asserted, not how fast it does it.
        figures = measure(page, url, seconds=2.0, tasks=1000, agents=50, min_draws=10)
    print(json.dumps(figures))
    for mode, r in figures.items():
        assert (r["tasks"], r["agents"]) == (1000, 50), mode
        assert r["draw_ms"]["n"] >= 10, (mode, r)  # it redrew while panning or zooming
        assert r["state_frames_per_s"] > 0, (mode, r)  # and the stream kept coming meanwhile

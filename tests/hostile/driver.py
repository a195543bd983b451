"""Runs hostile cases through ``missionctl``'s real entry point, in one process with 2 GB.

``python -m tests.hostile.driver CASES.json RESULTS.json`` sets ``RLIMIT_AS`` before importing
anything of missionctl, then runs each case's argv through :func:`missionctl.cli.main` with a
time limit, capturing its exit code, stdout and stderr, and whether an exception other than the
``SystemExit`` of ``main`` escaped (a traceback, MemoryError included). One process for every
case: each would otherwise pay a second of imports.
"""

from __future__ import annotations

import contextlib
import io
import json
import resource
import signal
import sys
import time
import traceback
from typing import Any

#: The address-space limit every case runs under.
MEMORY_LIMIT_BYTES = 2 * 2**30
#: The results' entry that holds the limits the driver ran under (no case has this name).
LIMIT_KEY = "_limits"


class CaseTimeout(BaseException):
    """Raised by the timer when a case runs past its time (BaseException: nothing catches it)."""


def _alarm(signum: int, frame: object) -> None:
    raise CaseTimeout


def run_case(argv: list[str], timeout_s: float) -> dict[str, Any]:
    from missionctl.cli import main

    out, err = io.StringIO(), io.StringIO()
    result: dict[str, Any] = {"exit": None, "escaped": None}
    start = time.monotonic()
    sys.argv = ["missionctl", *argv]
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            main()
        result["exit"] = 0
    except SystemExit as exc:
        result["exit"] = 0 if exc.code is None else exc.code
    except CaseTimeout:
        result["escaped"] = f"timed out after {timeout_s} s"
    except BaseException:  # a traceback is what the suite looks for
        result["escaped"] = traceback.format_exc(limit=8)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    result.update(stdout=out.getvalue(), stderr=err.getvalue(), seconds=time.monotonic() - start)
    return result


def main() -> None:
    cases_path, results_path = sys.argv[1], sys.argv[2]
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
    signal.signal(signal.SIGALRM, _alarm)
    with open(cases_path, encoding="utf-8") as handle:
        cases = json.load(handle)
    results = {name: run_case(case["argv"], case["timeout_s"]) for name, case in cases.items()}
    # What the cases ran under, read back from the kernel: the suite's test checks it.
    results[LIMIT_KEY] = {"rlimit_as": list(resource.getrlimit(resource.RLIMIT_AS))}
    with open(results_path, "w", encoding="utf-8") as handle:
        json.dump(results, handle)


if __name__ == "__main__":
    main()

"""The emulator's history stays bounded under a command flood (issue 17, item 12).

``python benchmarks/emulator_history.py`` feeds N COMMAND_LONGs (REQUEST_MESSAGE, answered with
an ACK and a message each) to one emulated vehicle in this process, with no socket in between,
and prints the commands it keeps, the memory the run leaves held (tracemalloc, in a second run)
and the time per command. The reference is the same vehicle with the unbounded
list it kept before (``commands_seen`` grew by one tuple per command, forever).
"""

from __future__ import annotations

import os
import sys
import time
import tracemalloc

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from missionctl.emulator.server import VehicleServer
from missionctl.mavlink import MavCmd, MsgId, ScaledClock
from missionctl.mavlink.codec import common


class _Sink:
    data = b""

    def write(self, buf: bytes) -> None:
        self.data = bytes(buf)


def _command_packet() -> bytes:
    mav = common().MAVLink(_Sink(), srcSystem=255, srcComponent=190)
    mav.send(mav.command_long_encode(1, 1, MavCmd.REQUEST_MESSAGE, 0, MsgId.AUTOPILOT_VERSION,
                                     0, 0, 0, 0, 0, 0))  # fmt: skip
    return bytes(mav.file.data)


def _feed(n: int, bounded: bool) -> VehicleServer:
    server = VehicleServer(system_id=1, gcs_address=("127.0.0.1", 9), clock=ScaledClock())
    server.on_error = lambda text: None
    if not bounded:
        server.commands_seen = []  # type: ignore[assignment]  # the history before the bound
    packet = _command_packet()
    for i in range(n):
        server._take(packet, float(i))
        server._queue.clear()  # what a socket would have sent
    return server


def run(n: int, *, bounded: bool) -> tuple[int, int, float]:
    """(commands kept, bytes the run left held, µs per command) after ``n`` commands."""
    start = time.perf_counter()
    timed = _feed(n, bounded)
    elapsed = time.perf_counter() - start
    kept = len(timed.commands_seen)
    timed._sock.close()
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    measured = _feed(n, bounded)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    held = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    measured._sock.close()
    return kept, held, elapsed / n * 1e6


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(
        "| commands | kept (bounded) | memory held | µs/command | kept (reference) | memory held |"
    )
    print("|---|---|---|---|---|---|")
    for n in (10_000, 100_000):
        kept, held, us = run(n, bounded=True)
        ref_kept, ref_held, _ = run(n, bounded=False)
        print(f"| {n:,} | {kept:,} | {held / 1024:.0f} KiB | {us:.0f} | {ref_kept:,} | "
              f"{ref_held / 1024:.0f} KiB |")  # fmt: skip


if __name__ == "__main__":
    main()

"""A passive Zenoh peer next to the coordinator, for ``benchmarks/fleet.py``: it records when
each announce and each award goes by, on this machine's monotonic clock.

``python benchmarks/fleet_observer.py LOCATOR --prefix P`` connects to the coordinator at
LOCATOR, subscribes to ``P/announce`` and ``P/award/*``, prints ``ready`` once subscribed, and on
``quit`` (or the end of stdin) prints one JSON line: ``[[t, "announce", round], [t, "award",
agent, seq, round], ...]`` (an award's round counts the rounds that gave awards, an announce's
every round announced). Frames are read without checking their seal (the observer holds no key):
the 9-byte header and the 16-byte tag of ``security: hmac`` are stripped.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any

import zenoh

from missionctl.protocol import Announce, Award, decode
from missionctl.transport.auth import OVERHEAD

_HEADER = 9


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("locator")
    parser.add_argument("--prefix", required=True)
    args = parser.parse_args()
    conf = zenoh.Config()
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", json.dumps([args.locator]))
    seen: list[list[Any]] = []
    lock = threading.Lock()

    def record(sample: zenoh.Sample) -> None:
        now = time.monotonic()
        frame = sample.payload.to_bytes()
        try:
            message = decode(frame[_HEADER : len(frame) - (OVERHEAD - _HEADER)])
        except Exception:  # not ours to judge: the coordinator counts the bad ones
            return
        with lock:
            if isinstance(message, Announce):
                seen.append([now, "announce", message.round])
            elif isinstance(message, Award):
                seen.append([now, "award", message.agent, message.seq, message.round])

    session = zenoh.open(conf)
    subs = [
        session.declare_subscriber(f"{args.prefix}/announce", record),
        session.declare_subscriber(f"{args.prefix}/award/*", record),
    ]
    print("ready", flush=True)
    for line in sys.stdin:
        if line.strip() == "quit":
            break
    for sub in subs:
        sub.undeclare()
    session.close()
    with lock:
        print(json.dumps(seen), flush=True)


if __name__ == "__main__":
    main()

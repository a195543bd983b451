"""Hostile Zenoh peers on the mission's network, each its own process (``python -m``).

``stranger LOCATOR... --prefix P --agent A --count N``
    A peer with a key of its own: N heartbeats claiming to be agent A on the coordinator's key,
    N awards for A on A's key, sealed with its key, then as many unsealed. Prints ``sent K``.
``replayer LOCATOR... --prefix P --agent A --count N --after-s S``
    A peer without the key that records the first N frames of A's heartbeats and awards, waits
    S seconds, and sends each again. Prints ``replayed K``.
"""

from __future__ import annotations

import argparse
import json
import time

import zenoh

from missionctl.protocol import Award, Heartbeat, TaskInfo, encode
from missionctl.transport.auth import Authenticator


def _session(locators: list[str]) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", json.dumps(locators))
    return zenoh.open(conf)


def stranger(session: zenoh.Session, prefix: str, agent: str, count: int) -> int:
    seal = Authenticator(b"not the mission key, not at all!").seal
    beat = Heartbeat(agent, 1.0, (0.0, 0.0, 1.0), "landed", None, (), None, "inspect", "")
    award = Award(agent, 10**6, 1, (TaskInfo("T1", (30.0, 30.0, 2.0)),))
    sent = 0
    time.sleep(1.0)  # the routes to the subscribers settle
    for topic, message in (
        (f"{prefix}/heartbeat/{agent}", beat),
        (f"{prefix}/award/{agent}", award),
    ):
        for _ in range(count):
            session.put(topic, seal(topic, encode(message)))
            session.put(topic, encode(message))
            sent += 2
            time.sleep(0.02)
    return sent


def replayer(session: zenoh.Session, prefix: str, agent: str, count: int, after_s: float) -> int:
    recorded: list[tuple[str, bytes]] = []

    def keep(sample: zenoh.Sample) -> None:
        topic = str(sample.key_expr)
        if sum(1 for t, _ in recorded if t == topic) < count:
            recorded.append((topic, sample.payload.to_bytes()))

    subs = [
        session.declare_subscriber(f"{prefix}/heartbeat/{agent}", keep),
        session.declare_subscriber(f"{prefix}/award/{agent}", keep),
    ]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len({t.split("/")[-2] for t, _ in recorded}) < 2:
        time.sleep(0.05)  # at least one heartbeat and one award
    time.sleep(after_s)
    for sub in subs:
        sub.undeclare()
    for topic, frame in list(recorded):
        session.put(topic, frame)
        time.sleep(0.02)
    return len(recorded)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("role", choices=["stranger", "replayer"])
    parser.add_argument("locators", nargs="+")
    parser.add_argument("--prefix", required=True)
    parser.add_argument("--agent", required=True)
    parser.add_argument("--count", type=int, default=5)
    parser.add_argument("--after-s", type=float, default=2.0)
    args = parser.parse_args()
    session = _session(args.locators)
    try:
        if args.role == "stranger":
            print(f"sent {stranger(session, args.prefix, args.agent, args.count)}", flush=True)
        else:
            n = replayer(session, args.prefix, args.agent, args.count, args.after_s)
            print(f"replayed {n}", flush=True)
        time.sleep(0.5)  # let the last frames leave before the session closes
    finally:
        session.close()


if __name__ == "__main__":
    main()

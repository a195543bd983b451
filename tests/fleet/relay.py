"""A relay of our own between network namespaces: loss, delay and cut links, as netem would.

This kernel has no ``netem`` queueing discipline. The test bed (:mod:`tests.fleet.netns`)
routes every packet between an agent's namespace and the coordinator's, both ways, through a
TUN device in the router namespace; this process (``python -m tests.fleet.relay TUN...``, run
in that namespace) reads each packet there, drops it with probability ``loss``, holds it for
``delay`` seconds, and writes it back, after which the kernel routes it on to its destination.
A cut link drops everything. Real TCP then sees real loss and delay: retransmissions, backoff,
a Zenoh session whose lease expires.

Commands, one per line on stdin: ``loss P``, ``delay S``, ``cut TUN on|off``, ``stats`` (a JSON
line of packets, bytes, packets dropped at random and packets dropped by a cut, per link and
direction), ``quit``. The relay prints ``ready`` once its
devices are open. Drops are drawn from a seeded generator.
"""

from __future__ import annotations

import fcntl
import heapq
import json
import os
import random
import select
import struct
import sys
import time
from collections import Counter

TUNSETIFF = 0x400454CA
IFF_TUN = 0x0001
IFF_NO_PI = 0x1000
#: Packets to the coordinator's subnet go "up"; the others "down".
UP_PREFIX = bytes([10, 77, 0])


def open_tun(name: str) -> int:
    fd = os.open("/dev/net/tun", os.O_RDWR)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TUN | IFF_NO_PI))
    os.set_blocking(fd, False)
    return fd


def main() -> None:
    names = sys.argv[1:]
    fds = {open_tun(name): name for name in names}
    rng = random.Random(15)
    loss, delay = 0.0, 0.0
    cut: set[str] = set()
    counts: Counter[str] = Counter()
    held: list[tuple[float, int, int, bytes]] = []
    order = 0
    print("ready", flush=True)
    stdin = sys.stdin.fileno()
    while True:
        timeout = max(0.0, held[0][0] - time.monotonic()) if held else 0.5
        ready, _, _ = select.select([stdin, *fds], [], [], timeout)
        for fd in ready:
            if fd == stdin:
                line = sys.stdin.readline().split()
                if not line or line[0] == "quit":
                    print(json.dumps(dict(counts)), flush=True)
                    return
                if line[0] == "loss":
                    loss = float(line[1])
                elif line[0] == "delay":
                    delay = float(line[1])
                elif line[0] == "cut":
                    (cut.add if line[2] == "on" else cut.discard)(line[1])
                elif line[0] == "stats":
                    print(json.dumps(dict(counts)), flush=True)
                continue
            name = fds[fd]
            while True:
                try:
                    packet = os.read(fd, 65535)
                except BlockingIOError:
                    break
                way = "up" if packet[16:19] == UP_PREFIX else "down"
                counts[f"{name} {way} packets"] += 1
                counts[f"{name} {way} bytes"] += len(packet)
                if name in cut:
                    counts[f"{name} {way} cut"] += 1
                    continue
                if rng.random() < loss:
                    counts[f"{name} {way} dropped"] += 1
                    continue
                order += 1
                heapq.heappush(held, (time.monotonic() + delay, order, fd, packet))
        now = time.monotonic()
        while held and held[0][0] <= now:
            _, _, fd, packet = heapq.heappop(held)
            try:
                os.write(fd, packet)
            except OSError:
                counts[f"{fds[fd]} write errors"] += 1


if __name__ == "__main__":
    main()

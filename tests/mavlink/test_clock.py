"""The shared PX4 clock: scaled wall time, and the elastic rehearsal clock that pauses for stalls
(wall time is injected, so nothing here depends on the machine's speed)."""

from __future__ import annotations

import queue
import threading

import pytest

from missionctl.mavlink import ScaledClock


class Wall:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_plain_clock_is_scaled_wall_time_whatever_the_gaps() -> None:
    wall = Wall()
    clock = ScaledClock(10.0, wall_s=wall)
    wall.t += 0.01
    assert clock.now_s() == pytest.approx(0.1)
    wall.t += 0.5  # a stall of the process: a real PX4 does not wait for us
    assert clock.now_s() == pytest.approx(5.1)
    assert clock.paused_s == 0.0


def test_an_elastic_clock_stands_still_for_the_excess_of_a_stall() -> None:
    wall = Wall()
    clock = ScaledClock(10.0, max_step_s=0.25, wall_s=wall)
    readings = []
    for gap_s in (0.01, 0.02, 0.5, 0.02, 0.025):
        wall.t += gap_s
        readings.append(clock.now_s())
    assert readings == pytest.approx([0.1, 0.3, 0.55, 0.75, 1.0])
    assert clock.paused_s == pytest.approx(4.75)
    assert clock.now_s() == readings[-1]  # no wall time passed: no clock time either


def test_an_elastic_clock_never_goes_back() -> None:
    wall = Wall()
    clock = ScaledClock(5.0, max_step_s=0.25, wall_s=wall)
    last = clock.now_s()
    for gap_s in [0.001, 0.3, 0.0, 0.05, 2.0, 0.01] * 5:
        wall.t += gap_s
        now = clock.now_s()
        assert 0.0 <= now - last <= 0.25 + 1e-12
        last = now


@pytest.mark.parametrize("kwargs", [{"time_scale": 0.0}, {"max_step_s": 0.0}])
def test_bad_clock_settings_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="must be positive"):
        ScaledClock(**kwargs)


class Member(threading.Thread):
    """A thread inside ``clock.member()`` that reads the clock when told to."""

    def __init__(self, clock: ScaledClock) -> None:
        super().__init__(daemon=True)
        self.clock = clock
        self.go = queue.Queue[bool]()
        self.read = queue.Queue[float]()

    def run(self) -> None:
        with self.clock.member():
            while self.go.get(timeout=10.0):
                self.read.put(self.clock.now_s())

    def now_s(self) -> float:
        self.go.put(True)
        return self.read.get(timeout=10.0)


def test_an_elastic_clock_waits_for_a_starved_member() -> None:
    # The setpoint thread (a member) does not get the CPU while others read the clock: PX4
    # time must not run past its 1 s offboard timeout meanwhile.
    wall = Wall()
    clock = ScaledClock(10.0, max_step_s=0.25, wall_s=wall)
    starved = Member(clock)
    starved.start()
    try:
        assert starved.now_s() == 0.0
        readings = []
        for _ in range(5):
            wall.t += 0.01
            readings.append(clock.now_s())
        assert readings == pytest.approx([0.1, 0.2, 0.25, 0.25, 0.25])
        wall.t += 0.01
        assert starved.now_s() == pytest.approx(0.35)  # its turn: it moves on, and the clock
        wall.t += 0.05
        assert clock.now_s() == pytest.approx(0.6)
        # Silent for longer than the stale limit: blocked or gone, it no longer holds it back.
        wall.t += 2.1
        assert clock.now_s() == pytest.approx(0.85)
        wall.t += 0.02
        assert clock.now_s() == pytest.approx(1.05)
    finally:
        starved.go.put(False)
        starved.join(10.0)
    wall.t += 0.02
    assert clock.now_s() == pytest.approx(1.25)


def test_membership_does_nothing_to_a_plain_clock() -> None:
    wall = Wall()
    clock = ScaledClock(10.0, wall_s=wall)
    member = Member(clock)
    member.start()
    try:
        assert member.now_s() == 0.0
        wall.t += 1.0
        assert clock.now_s() == pytest.approx(10.0)
    finally:
        member.go.put(False)
        member.join(10.0)

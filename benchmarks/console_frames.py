"""The operator console at scale: frame time in a real browser with 50 agents and 1,000 tasks.

Goal (issue 14): the page stays smooth, i.e. a redraw fits in a 60 Hz frame (16.7 ms) while the
live stream brings the whole fleet five times a second.

A :class:`SyntheticFleet` stands in for the mission behind the real API (``create_app`` on a
real uvicorn on loopback): agents fly along the drifts of a generated 300 x 200 m mine, tasks
go open → queued → executing → finished, events flow, each agent's behaviour tree is the
reference library's with moving statuses. So the figures are the page's (parse, panels, canvas),
not the auction's, which ``benchmarks/service_load.py`` measures. The page, in Debian's
chromium through Playwright, pans and zooms every animation frame for a few seconds; it times
each redraw and each state frame it takes in. The reference, in the same run, is the same page
with the field demo's size (3 agents, 7 tasks), so the ratio holds on a loaded machine. Run::

    .venv/bin/python benchmarks/console_frames.py [--seconds 5]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from missionctl.service.hub import EventHub
from missionctl.service.models import (
    AgentView,
    CommandResult,
    EventView,
    MissionView,
    NewTask,
    TaskEdit,
    TaskView,
    TreeNode,
)

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "capability_libraries" / "px4_quadrotor.yaml"
STEP_S = 0.2  # the synthetic mission's step [s of wall], like a served mission's
SPEED_MPS = 4.0


def scale_map() -> Any:
    from missionctl.maps.generators import generate_tunnels

    return generate_tunnels(seed=3, size_m=(300.0, 200.0, 8.0), resolution_m=0.5)


def _reference_tree() -> list[tuple[str, str, int]]:
    from missionctl.bt.mission_trees import mission_trees
    from missionctl.bt.tree import walk
    from missionctl.spec import load_library

    root = mission_trees(load_library(LIBRARY), "inspect").root
    return [(n.name, n.type, depth) for depth, n in walk(root)]


class SyntheticFleet:
    """A :class:`~missionctl.service.live.LiveMission` of ``agents`` agents and ``tasks``
    tasks on ``grid``, moved by :meth:`step` (a thread calls it every :data:`STEP_S`)."""

    def __init__(self, grid: Any, *, agents: int, tasks: int, seed: int = 1) -> None:
        self.hub = EventHub()
        self.lock = threading.Lock()
        rng = np.random.default_rng(seed)
        free = np.argwhere((grid.state == 0).any(axis=2))
        floor = np.argmax(grid.state == 0, axis=2)
        res, origin = grid.resolution_m, grid.origin_m

        def point(ij: np.ndarray, above_m: float) -> list[float]:
            i, j = int(ij[0]), int(ij[1])
            z = float(origin[2] + floor[i, j] * res) + above_m
            return [float(origin[0] + i * res), float(origin[1] + j * res), round(z, 2)]

        self.t_s = 0.0
        self.rounds = 0
        self.events: list[EventView] = []
        self.tree = _reference_tree()
        # Each agent patrols between two free points: a straight line, in and out of rock now
        # and then, which is all the page needs to draw.
        picks = free[rng.choice(len(free), size=(agents, 2), replace=False)]
        self.routes = [(point(a, 1.0), point(b, 1.5)) for a, b in picks]
        self.phase = rng.uniform(0, 2 * math.pi, agents)
        self.names = [f"a{k:02d}" for k in range(agents)]
        self.paths: dict[str, list[list[float]]] = {n: [] for n in self.names}
        spots = free[rng.choice(len(free), size=tasks, replace=False)]
        self.tasks = {
            f"T{k + 1}": TaskView(
                id=f"T{k + 1}",
                type="inspect",
                location_m=point(ij, 1.0),
                dwell_s=10.0,
                priority=0.0,
                requires=None,
                status="open",
                agent=None,
                added_s=0.0,
                assigned_s=None,
                finished_s=None,
            )
            for k, ij in enumerate(spots)
        }
        self.order = list(self.tasks)
        self.rev = 0
        self.revs = dict.fromkeys(self.tasks, 0)
        self._agents: list[AgentView] = []
        self._agents_json = b"[]"
        self.step()

    # -- the synthetic mission --------------------------------------------------------------
    def _event(self, type: str, **fields: Any) -> None:
        self.events.append(
            EventView(seq=len(self.events) + 1, t_s=round(self.t_s, 3), type=type, **fields)
        )

    def _set(self, task_id: str, **changes: Any) -> None:
        self.tasks[task_id] = self.tasks[task_id].model_copy(update=changes)
        self.rev += 1
        self.revs[task_id] = self.rev

    def step(self) -> None:
        with self.lock:
            self.t_s += STEP_S
            # Four task changes a step (20 a second): the next one along its life.
            for k in range(4):
                tid = self.order[(self.rounds * 4 + k) % len(self.order)]
                task = self.tasks[tid]
                agent = self.names[(self.rounds + k) % len(self.names)]
                nxt = {
                    "open": "queued",
                    "queued": "executing",
                    "executing": "finished",
                    "finished": "open",
                }
                status = nxt[task.status]
                self._set(tid, status=status, agent=None if status == "open" else agent)
                self._event(
                    {
                        "queued": "awarded",
                        "executing": "started",
                        "finished": "finished",
                        "open": "task_edited",
                    }[status],
                    agent=agent,
                    task=tid,
                )
            self.rounds += 1
            views = []
            for k, name in enumerate(self.names):
                (ax, ay, az), (bx, by, bz) = self.routes[k]
                length = math.dist((ax, ay), (bx, by)) or 1.0
                s = 0.5 - 0.5 * math.cos(self.phase[k] + self.t_s * SPEED_MPS / length)
                pos = [ax + (bx - ax) * s, ay + (by - ay) * s, az + (bz - az) * s]
                ds = math.sin(self.phase[k] + self.t_s * SPEED_MPS / length)
                heading = math.degrees(math.atan2((by - ay) * ds, (bx - ax) * ds))
                self.paths[name].append(pos)
                statuses = ["SUCCESS", "RUNNING", "FAILURE", "INVALID"]
                tree = [
                    TreeNode(name=n, type=t, depth=d, status=statuses[(i + self.rounds + k) % 4])  # type: ignore[arg-type]
                    for i, (n, t, d) in enumerate(self.tree)
                ]
                views.append(
                    AgentView(
                        name=name,
                        position_m=pos,
                        state=["to task", "inspecting", "returning", "hovering"][
                            (k + self.rounds // 25) % 4
                        ],
                        executing=self.order[(k * 7 + self.rounds) % len(self.order)],
                        queue=[
                            self.order[(k * 7 + self.rounds + j) % len(self.order)]
                            for j in range(1, 4)
                        ],
                        link=True,
                        lost=False,
                        command=None,
                        battery=0.9,
                        last_heard_s=round(self.t_s, 3),
                        distance_m=0.0,
                        home_m=self.routes[k][0],
                        heading_deg=round(heading, 1),
                        capabilities=[],
                        tree_type="inspect",
                        tree=tree,
                    )
                )
            from pydantic import TypeAdapter

            self._agents = views
            self._agents_json = TypeAdapter(list[AgentView]).dump_json(views)
        self.hub.notify()

    # -- LiveMission ------------------------------------------------------------------------
    def mission_view(self) -> MissionView:
        with self.lock:
            counts: dict[str, int] = {}
            for t in self.tasks.values():
                counts[t.status] = counts.get(t.status, 0) + 1
            return MissionView(
                name="console_scale",
                state="running",
                t_s=round(self.t_s, 3),
                policy="synthetic",
                rounds=self.rounds,
                tasks=counts,
                agents=len(self.names),
                started=True,
                last_event=len(self.events),
                settled=False,
            )

    def agents_view(self) -> list[AgentView]:
        return self._agents

    def agents_json(self) -> bytes:
        return self._agents_json

    def tasks_view(self) -> list[TaskView]:
        with self.lock:
            return list(self.tasks.values())

    def task_view(self, task_id: str) -> TaskView:
        return self.tasks[task_id]

    def tasks_since(self, rev: int) -> tuple[int, list[TaskView]]:
        with self.lock:
            return self.rev, [self.tasks[t] for t, r in self.revs.items() if r > rev or rev == 0]

    def trails(self, step_m: float) -> dict[str, list[list[float]]]:
        with self.lock:
            return {n: list(p) for n, p in self.paths.items()}

    def events_since(self, seq: int, limit: int) -> list[EventView]:
        return self.events[max(seq, 0) :][:limit]

    def last_seq(self) -> int:
        return len(self.events)

    def report(self) -> dict[str, Any]:
        return {
            "duration_s": self.t_s,
            "total_distance_m": 0.0,
            "distance_to_tasks_m": 0.0,
            "rounds": self.rounds,
            "bytes_exchanged": 0,
            "agents": [],
            "tasks": [],
            "events": [],
        }

    def add_task(self, body: NewTask) -> TaskView:
        raise NotImplementedError

    def edit_task(self, task_id: str, body: TaskEdit) -> TaskView:
        raise NotImplementedError

    def cancel_task(self, task_id: str) -> TaskView:
        raise NotImplementedError

    def command_agent(self, name: str, command: str) -> CommandResult:
        raise NotImplementedError

    def control(self, action: str) -> CommandResult:
        raise NotImplementedError


@contextlib.contextmanager
def served_fleet(grid: Any, *, agents: int, tasks: int) -> Iterator[str]:
    """The console and API of a :class:`SyntheticFleet` on a real uvicorn on 127.0.0.1; yields
    its URL. The fleet steps every :data:`STEP_S` until the block ends."""
    import uvicorn

    from missionctl.console import STATIC_DIR
    from missionctl.service.api import create_app
    from missionctl.service.mapview import MapSlicer, map_view

    fleet = SyntheticFleet(grid, agents=agents, tasks=tasks)
    homes = {n: r[0] for n, r in zip(fleet.names, fleet.routes, strict=True)}
    app = create_app(
        fleet,  # type: ignore[arg-type]  # a stand-in with ServedMission's methods
        map_view=map_view(grid, homes),
        map_slicer=MapSlicer(grid),
        static_dir=STATIC_DIR,
    )
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(64)
    server = uvicorn.Server(
        uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")
    )
    serving = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    serving.start()
    stop = threading.Event()

    def run() -> None:
        while not stop.wait(STEP_S):
            fleet.step()

    stepping = threading.Thread(target=run, daemon=True)
    stepping.start()
    while not server.started:
        time.sleep(0.01)
    try:
        yield f"http://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        stop.set()
        app.state.closing = True
        fleet.hub.notify()
        server.should_exit = True
        serving.join(10)
        stepping.join(10)
        sock.close()


#: Pans (or pans and zooms) the map every animation frame for ``seconds``, then returns the
#: page's own timings: a redraw each frame, as while an operator drags the map or a task (pan)
#: or turns the wheel without pause (zoom: the task layer is redrawn every frame).
MEASURE_JS = """async ([seconds, zoom, minDraws]) => {
  const c = window.missionctlConsole;
  c.view.drawMs.length = 0; c.view.frameGaps.length = 0; c.store.ingestMs.length = 0;
  c.view._lastDrawAt = 0;
  const frames0 = c.store.frames;
  const t0 = performance.now();
  await new Promise((done) => {
    const tick = (now) => {
      const k = (now - t0) / 1000;
      c.view.panBy(Math.cos(k * 2) * 6, Math.sin(k * 3) * 4);
      if (zoom) c.view.zoomAt(1 + 0.02 * Math.sin(k * 5));
      // At least `seconds`, and on a loaded machine on until the page has drawn minDraws
      // frames and taken a state frame (at most a minute), so that a test sees it keep up.
      const short = c.view.drawMs.length < minDraws || c.store.frames === frames0;
      if (now - t0 < seconds * 1000 || (short && now - t0 < 60000)) requestAnimationFrame(tick);
      else done();
    };
    requestAnimationFrame(tick);
  });
  return {draw_ms: c.view.drawMs.slice(), gaps_ms: c.view.frameGaps.slice(),
          ingest_ms: c.store.ingestMs.slice(), state_frames: c.store.frames - frames0,
          tasks: c.store.tasks.size, agents: c.store.agents.size,
          wall_s: (performance.now() - t0) / 1000};
}"""


def measure(
    page: Any, url: str, *, seconds: float, tasks: int, agents: int, min_draws: int = 0
) -> dict[str, dict[str, Any]]:
    """Open the console at ``url`` in ``page``, wait for the whole fleet, and time it panning
    and zooming (``{"pan": figures, "zoom": figures}``) for ``seconds``, or longer (up to a
    minute) until it has drawn ``min_draws`` frames and taken a state frame in each."""
    page.goto(url)
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.wait_for_function(
        f"window.missionctlConsole.store.tasks.size === {tasks}"
        f" && window.missionctlConsole.store.agents.size === {agents}",
        timeout=60_000,
    )
    # The agent panel open on an agent: its tree redrawn with every frame too.
    page.click("#fleet tbody tr button")
    return {
        mode: summarize(page.evaluate(MEASURE_JS, [seconds, mode == "zoom", min_draws]))
        for mode in ("pan", "zoom")
    }


def summarize(raw: dict[str, Any]) -> dict[str, Any]:
    def stats(values: list[float]) -> dict[str, float]:
        if not values:
            return {"n": 0, "p50": math.nan, "p95": math.nan, "max": math.nan}
        a = np.asarray(values)
        return {
            "n": len(a),
            "p50": float(np.percentile(a, 50)),
            "p95": float(np.percentile(a, 95)),
            "max": float(a.max()),
        }

    return {
        "draw_ms": stats(raw["draw_ms"]),
        "frame_gap_ms": stats(raw["gaps_ms"]),
        "ingest_ms": stats(raw["ingest_ms"]),
        "fps": len(raw["draw_ms"]) / raw["wall_s"],
        "state_frames_per_s": raw["state_frames"] / raw["wall_s"],
        "tasks": raw["tasks"],
        "agents": raw["agents"],
    }


@contextlib.contextmanager
def chromium() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    from tests.console.conftest import CHROMIUM, CHROMIUM_FLAGS, VIEWPORT

    with sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
        context = p.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport=VIEWPORT,
        )
        try:
            yield context.new_page()
        finally:
            context.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="how long each measurement pans")
    args = parser.parse_args()
    grid = scale_map()
    rows = []
    with chromium() as page:
        for agents, tasks in ((3, 7), (50, 1000)):
            with served_fleet(grid, agents=agents, tasks=tasks) as url:
                rows.append(
                    (
                        agents,
                        tasks,
                        measure(page, url, seconds=args.seconds, tasks=tasks, agents=agents),
                    )
                )
    print(f"load average: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(
        "| agents x tasks | map | redraw p50 / p95 / max [ms] | frame gap p50 / p95 [ms] | fps"
        " | state frame taken in p50 / p95 [ms] | state frames/s |"
    )
    print("|---|---|---|---|---|---|---|")
    for agents, tasks, both in rows:
        for mode, r in both.items():
            d, g, i = r["draw_ms"], r["frame_gap_ms"], r["ingest_ms"]
            print(
                f"| {agents} x {tasks} | {mode} | {d['p50']:.2f} / {d['p95']:.2f} / {d['max']:.1f} "
                f"| {g['p50']:.1f} / {g['p95']:.1f} | {r['fps']:.0f} "
                f"| {i['p50']:.2f} / {i['p95']:.2f} "
                f"| {r['state_frames_per_s']:.1f} |"
            )
    for mode in ("pan", "zoom"):
        ref, big = rows[0][2][mode], rows[1][2][mode]
        ratio = big["draw_ms"]["p95"] / ref["draw_ms"]["p95"]
        print(f"{mode}: redraw p95 ratio (50 x 1000 / 3 x 7): {ratio:.1f}")
    print(json.dumps({f"{a}x{t}": r for a, t, r in rows}))


if __name__ == "__main__":
    main()

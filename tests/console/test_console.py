"""The operator console in a real browser (Debian's chromium through Playwright) on a real
``missionctl serve`` of the field demo at --time-scale 20: what an operator sees and does.

Everything waits on conditions (the page's own state, the API), never on sleeps, so that a
loaded machine only makes it slower.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from tests.conftest import FIELD_DEMO
from tests.service.procs import ServeProcess

# Points of the field demo's generated mine (checked against GET /api/map below).
ROCK = (10.0, 45.0)  # 12 m from any free space
FREE_ADD = (55.0, 40.0)  # the north drift at x = 55, between T2 and T6
FREE_DROP = (55.0, 45.0)
FREE_INSPECT = (80.0, 45.0)  # the drift at x = 80, north of T5
WAIT_MS = 60_000


@pytest.fixture
def served() -> Iterator[str]:
    """A ``missionctl serve`` of the field demo at 20x, not started yet."""
    server = ServeProcess(
        "serve", str(FIELD_DEMO), "--time-scale", "20", "--port", "0", "--start", "paused"
    )
    try:
        yield server.wait_ready()
    finally:
        server.kill()


def _column(m: dict[str, Any], x: float, y: float) -> tuple[int, float | None]:
    i = int((x - m["bounds_min_m"][0]) / m["resolution_m"])
    j = int((y - m["bounds_min_m"][1]) / m["resolution_m"])
    return m["top"][j][i], m["floor_m"][j][i]


def _click(page: Any, x: float, y: float) -> None:
    px, py = page.evaluate(f"window.missionctlConsole.toPage({x}, {y})")
    page.mouse.click(px, py)


def _task(url: str, task_id: str) -> dict[str, Any]:
    r = httpx.get(f"{url}/api/tasks/{task_id}")
    assert r.status_code == 200, r.text
    return dict(r.json())


def _wait_js(page: Any, condition: str, what: str) -> None:
    try:
        page.wait_for_function(condition, timeout=WAIT_MS, polling=100)
    except Exception as exc:
        shown = page.evaluate(
            "['mission-state', 'mission-error', 'add-refusal', 'task-refusal', 'agent-refusal']"
            ".map(id => id + ': ' + document.getElementById(id).textContent).join('; ')"
        )
        raise AssertionError(
            f"the page did not show {what} within {WAIT_MS / 1000:.0f} s ({shown})"
        ) from exc


def test_an_operator_runs_the_field_demo_from_the_console(
    served: str, page: Any, tmp_path: Path
) -> None:
    url = served
    m = httpx.get(f"{url}/api/map").json()
    assert _column(m, *ROCK)[0] == 1 and all(
        _column(m, *p)[0] == 0 for p in (FREE_ADD, FREE_DROP, FREE_INSPECT)
    )
    floor = _column(m, *FREE_ADD)[1]
    assert floor is not None

    page.goto(url)
    page.wait_for_selector("body[data-ready=true]", timeout=WAIT_MS)
    _wait_js(page, "window.missionctlConsole.store.agents.size === 3", "the three agents")
    assert page.inner_text("#mission-state") == "NOT STARTED"

    # A click in rock: the form opens there and asks the server at once; its refusal shows in
    # the form and on the map, with the nearest free point it names.
    _click(page, *ROCK)
    page.wait_for_selector("#add-form:not([hidden])")
    assert "in rock" in page.inner_text("#add-snap")
    refusal = page.wait_for_selector("#add-refusal:not(:empty)", timeout=WAIT_MS).inner_text()
    assert "is inside rock" in refusal and "nearest free point" in refusal, refusal
    assert page.evaluate("window.missionctlConsole.view.notes[0].text") == refusal
    assert page.is_visible("#add-use-nearest")
    page.click("#add-close")

    # A click on free space adds a task there, at the floor + 1 m; paused, it stays open.
    _click(page, *FREE_ADD)
    page.wait_for_selector("#add-form:not([hidden])")
    assert page.input_value("#add-form [name=taskid]") == "P1"
    page.fill("#add-form [name=dwell]", "5")
    page.click("#add-submit")
    page.wait_for_selector("#add-form", state="hidden", timeout=WAIT_MS)
    added = _task(url, "P1")
    assert added["status"] == "open" and added["dwell_s"] == 5.0
    assert math.dist(added["location_m"][:2], FREE_ADD) < 0.05
    assert added["location_m"][2] == pytest.approx(floor + 1.0)

    # Drag it: the API has it where it was dropped.
    start = page.evaluate(f"window.missionctlConsole.toPage({FREE_ADD[0]}, {FREE_ADD[1]})")
    end = page.evaluate(f"window.missionctlConsole.toPage({FREE_DROP[0]}, {FREE_DROP[1]})")
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move((start[0] + end[0]) / 2, (start[1] + end[1]) / 2, steps=4)
    page.mouse.move(*end, steps=4)
    page.mouse.up()
    _wait_js(
        page,
        f"(() => {{ const t = window.missionctlConsole.store.tasks.get('P1');"
        f" return t && Math.abs(t.location_m[1] - {FREE_DROP[1]}) < 0.6; }})()",
        "P1 moved",
    )
    moved = _task(url, "P1")
    assert math.dist(moved["location_m"][:2], FREE_DROP) < 0.6  # within a pixel at this zoom
    assert moved["location_m"][2] == pytest.approx(added["location_m"][2])

    # Cancel it from its panel.
    assert page.inner_text("#task-title") == "P1"
    page.click("#task-cancel")
    _wait_js(
        page,
        "window.missionctlConsole.store.tasks.get('P1').status === 'cancelled'",
        "P1 cancelled",
    )
    assert _task(url, "P1")["status"] == "cancelled"

    # Start: the three agents move.
    homes = {a["name"]: a["position_m"] for a in httpx.get(f"{url}/api/agents").json()}
    page.click("#btn-start")
    _wait_js(
        page,
        "[...window.missionctlConsole.store.agents.values()].every(a => "
        f"Math.hypot(a.position_m[0] - ({{...{homes!r}}})[a.name][0],"
        f" a.position_m[1] - ({{...{homes!r}}})[a.name][1]) > 2)",
        "all three agents away from home",
    )

    # A task clicked on free space is awarded. Its dwell (60 s, 3 s of wall time) leaves the
    # operator time to pause the mission before it is done, however loaded the machine.
    _click(page, *FREE_INSPECT)
    page.wait_for_selector("#add-form:not([hidden])")
    task_id = page.input_value("#add-form [name=taskid]")
    assert task_id == "P2"
    page.fill("#add-form [name=dwell]", "60")
    page.click("#add-submit")
    page.wait_for_selector("#add-form", state="hidden", timeout=WAIT_MS)
    _wait_js(
        page,
        f"[...document.querySelectorAll('#events li')].some(li => li.dataset.type === 'awarded'"
        f" && li.textContent.includes('{task_id} →'))",
        f"{task_id} awarded in the event log",
    )

    # Pause the mission, to look at the agent and command it while nothing moves.
    page.click("#btn-pause")
    _wait_js(page, "document.getElementById('mission-state').textContent === 'paused'", "paused")
    assert httpx.get(f"{url}/api/mission").json()["state"] == "paused"
    holder = _task(url, task_id)["agent"]
    assert holder is not None and _task(url, task_id)["status"] != "finished"
    # Its agent, selected in the fleet list: its state, queue and live tree show.
    page.click(f"#fleet button[aria-label='Select agent {holder}']")
    _wait_js(page, f"document.getElementById('agent-title').textContent === {holder!r}", holder)
    page.wait_for_selector("#agent-tree [role=treeitem]")
    assert page.locator("#agent-tree [data-status=RUNNING]").count() >= 1
    screenshot = tmp_path / "console.png"
    page.screenshot(path=str(screenshot))
    _check_not_blank(screenshot)
    _check_drawn(page)

    # Hold the agent and let it go again; resume the mission: the task is inspected.
    page.click("#agent-panel [data-command=hold]")
    _wait_js(
        page, "document.getElementById('agent-refusal').textContent.includes('hold sent')", "hold"
    )
    agent = next(a for a in httpx.get(f"{url}/api/agents").json() if a["name"] == holder)
    assert agent["command"] == "hold"
    page.click("#agent-panel [data-command=resume]")
    _wait_js(
        page, "document.getElementById('agent-refusal').textContent.includes('resume sent')", "go"
    )
    page.click("#btn-resume")
    _wait_js(page, "document.getElementById('mission-state').textContent === 'running'", "running")
    assert httpx.get(f"{url}/api/mission").json()["state"] == "running"

    _wait_js(
        page,
        f"window.missionctlConsole.store.tasks.get({task_id!r}).status === 'finished'",
        f"{task_id} finished",
    )
    done = _task(url, task_id)
    assert done["status"] == "finished" and done["agent"] == holder

    target = os.environ.get("MISSIONCTL_SCREENSHOT_DIR")
    if target:  # MISSIONCTL_SCREENSHOT_DIR=docs pytest tests/console: the picture in operator.md
        shutil.copy(screenshot, Path(target) / "console.png")


def _check_not_blank(path: Path) -> None:
    """The screenshot shows a page, not one colour: the map's free space and rock and more."""
    from PIL import Image

    image = np.asarray(Image.open(path).convert("RGB"))
    colours, counts = np.unique(image.reshape(-1, 3), axis=0, return_counts=True)
    assert len(colours) > 50 and counts.max() / counts.sum() < 0.6


def _check_drawn(page: Any) -> None:
    """The map canvas, read in the same tick as the page's agents: free space and rock are
    drawn, and every agent is drawn in its state's colour where the page has it."""
    import base64
    import io

    from PIL import Image

    shot = page.evaluate(
        """(() => {
        const c = window.missionctlConsole;
        c.view.draw();
        const css = getComputedStyle(document.documentElement);
        return {
          png: c.view.canvas.toDataURL('image/png'),
          dpr: c.view.dpr,
          agents: [...c.store.agents.values()].map(a => [a.name,
            css.getPropertyValue('--agent-' + c.palette.agentKind(a)).trim(),
            c.view.toScreen(a.position_m[0], a.position_m[1])]),
        };
        })()"""
    )
    data = base64.b64decode(shot["png"].split(",", 1)[1])
    canvas = np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)

    def share(colour: tuple[int, int, int], tolerance: int) -> float:
        return float((np.abs(canvas - np.array(colour)).max(axis=2) <= tolerance).mean())

    free, rock = share((0xE9, 0xEE, 0xF2), 20), share((0x2E, 0x32, 0x3A), 12)
    assert free > 0.05 and rock > 0.2, f"free {free:.3f}, rock {rock:.3f} of the map"
    assert len(shot["agents"]) == 3
    for name, hex_colour, (sx, sy) in shot["agents"]:
        rgb = np.array([int(hex_colour[k : k + 2], 16) for k in (1, 3, 5)])
        x, y = round(sx * shot["dpr"]), round(sy * shot["dpr"])
        patch = canvas[max(0, y - 8) : y + 9, max(0, x - 8) : x + 9]
        hits = int((np.abs(patch - rgb).max(axis=2) <= 24).sum())
        assert hits >= 8, f"{name} is not drawn at ({x}, {y}) in {hex_colour} ({hits} pixels)"


def test_every_click_action_has_a_keyboard_path(served: str, page: Any) -> None:
    url = served
    page.goto(url)
    page.wait_for_selector("body[data-ready=true]", timeout=WAIT_MS)
    _wait_js(page, "window.missionctlConsole.store.agents.size === 3", "the three agents")
    keys = page.keyboard

    # Add a task by its coordinates: z follows the floor under x, y.
    page.focus("#open-add")
    keys.press("Enter")
    assert page.evaluate("document.activeElement.name") == "x"
    keys.type("55")
    keys.press("Tab")
    keys.type("40")
    assert page.input_value("#add-form [name=z]") == "2"
    keys.press("Enter")
    page.wait_for_selector("#add-form", state="hidden", timeout=WAIT_MS)
    assert _task(url, "P1")["location_m"] == [55.0, 40.0, 2.0]

    # A refusal shows in the form: the id is taken.
    page.focus("#open-add")
    keys.press("Enter")
    keys.type("30")
    keys.press("Tab")
    keys.type("30")
    page.fill("#add-form [name=taskid]", "T1")
    keys.press("Enter")
    page.wait_for_selector("#add-refusal:not(:empty)", timeout=WAIT_MS)
    assert page.inner_text("#add-refusal") == "task id 'T1' is already taken"
    keys.press("Escape")
    assert page.is_hidden("#add-form")

    # Move it from its panel (the keyboard's drag), once into rock: refused there, then to the
    # nearest free point the server names.
    page.focus("#tasks button[aria-label='Select task P1']")
    keys.press("Enter")
    _wait_js(page, "document.getElementById('task-title').textContent === 'P1'", "P1 selected")
    page.fill("#task-panel [name=y]", "45")
    page.focus("#task-panel [name=y]")
    keys.press("Enter")
    _wait_js(
        page, "window.missionctlConsole.store.tasks.get('P1').location_m[1] === 45", "P1 moved"
    )
    assert _task(url, "P1")["location_m"] == [55.0, 45.0, 2.0]
    page.fill("#task-panel [name=x]", "10")
    page.focus("#task-panel [name=x]")
    keys.press("Enter")
    _wait_js(page, "document.getElementById('task-refusal').textContent.includes('rock')", "no")
    refusal = page.inner_text("#task-refusal")
    assert refusal.startswith("task 'P1': location_m: (10.00, 45.00, 2.00) is inside rock"), refusal
    assert page.inner_text(".mapnote") == refusal
    page.focus("#task-use-nearest")
    keys.press("Enter")
    keys.press("Enter")  # the focus is on Move / save
    _wait_js(
        page, "window.missionctlConsole.store.tasks.get('P1').location_m[0] !== 55", "P1 snapped"
    )
    nearest = httpx.post(f"{url}/api/tasks", json={"id": "X", "location_m": [10, 45, 2]}).json()
    assert _task(url, "P1")["location_m"] == nearest["nearest_free_m"]

    # Cancel it.
    page.focus("#task-cancel")
    keys.press("Enter")
    _wait_js(
        page, "window.missionctlConsole.store.tasks.get('P1').status === 'cancelled'", "cancel"
    )

    # Command an agent, picked in the fleet list.
    page.focus("#fleet button[aria-label='Select agent uav2']")
    keys.press("Enter")
    _wait_js(page, "document.getElementById('agent-title').textContent === 'uav2'", "uav2")
    page.focus("#agent-panel [data-command=hold]")
    keys.press("Enter")
    _wait_js(
        page, "document.getElementById('agent-refusal').textContent === 'hold sent to uav2'", "hold"
    )
    assert (
        next(a for a in httpx.get(f"{url}/api/agents").json() if a["name"] == "uav2")["command"]
        == "hold"
    )

    # A slice for a mine with levels: the view and a click's floor come from that layer.
    page.focus("#view-mode")
    page.select_option("#view-mode", "slice")
    page.focus("#slice-z")
    keys.press("End")  # the top layer: rock over the drifts, and the slider's change event
    _wait_js(page, "window.missionctlConsole.grid.layer === 15", "the top layer")
    assert page.evaluate("window.missionctlConsole.grid.view.code.every(c => c !== 0)")
    keys.press("Home")
    for _ in range(4):
        keys.press("ArrowRight")  # z 2.0 m: the drifts, with their floor at 1.0 m
    _wait_js(page, "window.missionctlConsole.grid.layer === 4", "the layer at 2 m")
    point = page.evaluate("window.missionctlConsole.actions.taskPoint(30, 30)")
    assert point["at"] == [30.0, 30.0, 2.0] and point["free"]

    # Start the mission.
    page.focus("#btn-start")
    keys.press("Enter")
    _wait_js(page, "document.getElementById('mission-state').textContent === 'running'", "running")

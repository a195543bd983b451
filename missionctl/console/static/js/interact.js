// What the operator does: click the map to add a task, drag a task that has not started,
// select agents and tasks, command an agent, control the mission. Each action also has a
// keyboard path (the forms). Every refusal of the API shows its message where it belongs:
// in the form or panel that sent it, and pinned on the map at the point it concerns.

import { ApiError, api } from "./api.js";
import { FREE, UNKNOWN } from "./grid.js";
import { fmt } from "./panels.js";
import { emit, fleetCapabilities, nextTaskId, putTask, select, store } from "./store.js";

const $ = (id) => document.getElementById(id);
//: A click this close to free space [m] is taken for a point at its edge, and snapped to it.
export const SNAP_RADIUS_M = 2.0;
const DRAG_PX = 4;

const round2 = (v) => Math.round(v * 100) / 100;

function heightAboveFloor() {
  const h = Number($("inspect-height").value);
  return Number.isFinite(h) && h >= 0 ? h : 1.0;
}

// Where a task clicked at (x, y) goes: on free space (snapped to the nearest free column within
// SNAP_RADIUS_M of a click in rock or unknown space), at `above` over the floor under it and
// no higher than the roof over it. `note` says what was changed, for the operator to see.
export function taskPoint(grid, x, y, above = heightAboveFloor()) {
  const clicked = grid.column(x, y);
  let col = clicked;
  let [px, py] = [x, y];
  const notes = [];
  if (clicked.code !== FREE) {
    const what = clicked.outside ? "outside the map" : clicked.code === UNKNOWN ? "in unknown space" : "in rock";
    const near = grid.nearestFree(x, y, SNAP_RADIUS_M);
    if (near) {
      [px, py] = [near.x, near.y];
      col = grid.column(px, py);
      notes.push(`snapped ${near.d.toFixed(1)} m from ${what.replace("in ", "")} to free space`);
    } else {
      notes.push(`${what}, more than ${SNAP_RADIUS_M} m from free space`);
    }
  }
  let z;
  if (!Number.isNaN(col.floor)) {
    z = col.floor + above;
    if (!Number.isNaN(col.ceiling) && z > col.ceiling) {
      z = col.ceiling;
      notes.push(`held under the roof at z ${z.toFixed(1)} m`);
    }
  } else {
    z = (grid.layer !== null ? grid.view.z : grid.min[2] + grid.res / 2) + above;
  }
  return { clicked: [x, y], at: [round2(px), round2(py), round2(z)], note: notes.join("; "), free: col.code === FREE };
}

function refusalText(e) {
  return e instanceof ApiError ? e.message : String(e);
}

export function wire({ canvas, view, grid }) {
  const form = $("add-form");
  const mapbox = canvas.parentElement;

  // -- pointer on the map -------------------------------------------------------------------
  let press = null; // {x, y, kind: "pan" | "drag", task, moved}

  function local(e) {
    const r = canvas.getBoundingClientRect();
    return [e.clientX - r.left, e.clientY - r.top];
  }

  canvas.addEventListener("pointerdown", (e) => {
    if (e.button !== 0) return;
    const [sx, sy] = local(e);
    const task = view.taskAt(sx, sy);
    const movable = task && (task.status === "open" || task.status === "queued") && !view.agentAt(sx, sy);
    press = { sx, sy, moved: false, kind: movable ? "drag" : "pan", task: movable ? task : null };
    canvas.setPointerCapture(e.pointerId);
  });

  canvas.addEventListener("pointermove", (e) => {
    const [sx, sy] = local(e);
    const [wx, wy] = view.toWorld(sx, sy);
    readout(wx, wy);
    if (!press) {
      const t = view.taskAt(sx, sy);
      canvas.classList.toggle("over-task", Boolean(t && (t.status === "open" || t.status === "queued")));
      canvas.classList.toggle("over-agent", Boolean(view.agentAt(sx, sy)));
      return;
    }
    if (!press.moved && Math.hypot(sx - press.sx, sy - press.sy) < DRAG_PX) return;
    press.moved = true;
    if (press.kind === "pan") {
      canvas.classList.add("panning");
      view.panBy(sx - (press.lx ?? press.sx), sy - (press.ly ?? press.sy));
      press.lx = sx;
      press.ly = sy;
    } else {
      view.overlay.drag = { task: press.task.id, from: press.task.location_m, at: [wx, wy] };
      view.requestDraw();
    }
  });

  canvas.addEventListener("pointerup", (e) => {
    if (!press) return;
    const p = press;
    press = null;
    canvas.classList.remove("panning");
    const [sx, sy] = local(e);
    const [wx, wy] = view.toWorld(sx, sy);
    if (p.kind === "drag" && p.moved) {
      dropTask(p.task, wx, wy);
      return;
    }
    if (p.moved) return;
    const agent = view.agentAt(sx, sy);
    if (agent) return select({ agent: agent.name });
    const task = view.taskAt(sx, sy);
    if (task) return select({ task: task.id });
    openAddForm(taskPoint(grid, wx, wy), [sx, sy]);
  });

  canvas.addEventListener("pointercancel", () => {
    press = null;
    view.overlay.drag = null;
    view.requestDraw();
  });

  canvas.addEventListener(
    "wheel",
    (e) => {
      e.preventDefault();
      const [sx, sy] = local(e);
      view.zoomAt(Math.exp(-e.deltaY * 0.0015), sx, sy);
    },
    { passive: false },
  );

  canvas.addEventListener("keydown", (e) => {
    const step = 60;
    const keys = {
      ArrowLeft: () => view.panBy(step, 0),
      ArrowRight: () => view.panBy(-step, 0),
      ArrowUp: () => view.panBy(0, step),
      ArrowDown: () => view.panBy(0, -step),
      "+": () => view.zoomAt(1.25),
      "=": () => view.zoomAt(1.25),
      "-": () => view.zoomAt(0.8),
      f: () => view.fit(),
    };
    if (keys[e.key]) {
      keys[e.key]();
      e.preventDefault();
    }
  });

  function readout(wx, wy) {
    const c = grid.column(wx, wy);
    const what = c.outside ? "outside" : c.code === FREE ? "free" : c.code === UNKNOWN ? "unknown" : "rock";
    const floor = Number.isNaN(c.floor) ? "" : ` · floor ${c.floor.toFixed(1)} m`;
    $("cursor-readout").textContent = `x ${wx.toFixed(1)}, y ${wy.toFixed(1)} · ${what}${floor}`;
  }

  $("zoom-in").addEventListener("click", () => view.zoomAt(1.25));
  $("zoom-out").addEventListener("click", () => view.zoomAt(0.8));
  $("zoom-fit").addEventListener("click", () => view.fit());

  // -- dragging a task ----------------------------------------------------------------------
  async function dropTask(task, wx, wy) {
    // Keep the task's height over its floor where it goes.
    const under = grid.column(task.location_m[0], task.location_m[1]);
    const above = Number.isNaN(under.floor) ? heightAboveFloor() : Math.max(0, task.location_m[2] - under.floor);
    const point = taskPoint(grid, wx, wy, above);
    view.overlay.drag = { task: task.id, from: task.location_m, at: point.at };
    view.requestDraw();
    select({ task: task.id });
    try {
      const moved = await api("PATCH", `/api/tasks/${encodeURIComponent(task.id)}`, { location_m: point.at });
      putTask(moved);
      taskMessage(point.note ? `moved to ${fmt.xyz(moved.location_m)} (${point.note})` : `moved to ${fmt.xyz(moved.location_m)}`, true);
    } catch (e) {
      taskRefused(e, point.at);
    } finally {
      view.overlay.drag = null;
      view.requestDraw();
    }
  }

  // -- adding a task --------------------------------------------------------------------------
  let pending = null;

  function fillCapabilities() {
    const sel = form.requires;
    const have = [...sel.options].map((o) => o.value);
    for (const c of fleetCapabilities()) {
      if (!have.includes(c)) sel.add(new Option(c, c));
    }
  }

  function place(point, anchor) {
    pending = point;
    view.overlay.pending = { clicked: point.clicked, at: point.at, refused: false };
    view.requestDraw();
    form.x.value = point.at[0];
    form.y.value = point.at[1];
    form.z.value = point.at[2];
    $("add-snap").textContent = point.note;
    if (anchor) moveFormBeside(anchor, []);
  }

  // Put the form beside the screen point `anchor` (right, left, below, above: the first place
  // that fits in the map and covers neither it nor any of `others`, such as the nearest free
  // point the server named).
  let formAnchor = null;
  function moveFormBeside(anchor, others) {
    formAnchor = anchor;
    const [sx, sy] = anchor;
    const w = mapbox.clientWidth;
    const h = mapbox.clientHeight;
    const fw = form.offsetWidth || 268;
    const fh = form.offsetHeight || 300;
    const fit = ([l, t]) => [Math.max(8, Math.min(l, w - fw - 8)), Math.max(52, Math.min(t, h - fh - 40))];
    const places = [
      [sx + 18, sy - 40],
      [sx - 18 - fw, sy - 40],
      [sx - fw / 2, sy + 24],
      [sx - fw / 2, sy - fh - 24],
    ].map(fit);
    const covers = ([l, t], [px, py]) => px > l - 10 && px < l + fw + 10 && py > t - 10 && py < t + fh + 10;
    const points = [anchor, ...others];
    const [left, top] = places.find((p) => !points.some((q) => covers(p, q))) ?? places[0];
    form.style.left = `${Math.round(left)}px`;
    form.style.top = `${Math.round(top)}px`;
  }

  function openAddForm(point, anchor) {
    fillCapabilities();
    const wasOpen = !form.hidden;
    form.hidden = false;
    if (!wasOpen || !form.taskid.value || store.tasks.has(form.taskid.value)) form.taskid.value = nextTaskId();
    $("add-refusal").textContent = "";
    $("add-use-nearest").hidden = true;
    if (!anchor) {
      formAnchor = null;
      form.style.left = "8px";
      form.style.top = "52px";
    }
    if (point) place(point, anchor);
    else {
      pending = null;
      view.overlay.pending = null;
      $("add-snap").textContent = "type x and y: z follows the floor there";
    }
    (point ? $("add-submit") : form.x).focus();
    // A click in rock or unknown space, too far from free space to snap: ask the server at
    // once, so that the operator reads its diagnosis and the nearest free point it names.
    if (point && !point.free) form.requestSubmit();
  }

  function closeAddForm() {
    form.hidden = true;
    pending = null;
    view.overlay.pending = null;
    view.clearNotes(); // a refusal pinned for the form goes with it
    view.requestDraw();
  }

  // Typing x or y moves the marker and takes z from the floor there (until z is typed).
  let zTyped = false;
  for (const name of ["x", "y"]) {
    form[name].addEventListener("input", () => {
      const x = Number(form.x.value);
      const y = Number(form.y.value);
      if (form.x.value === "" || form.y.value === "" || !Number.isFinite(x) || !Number.isFinite(y)) return;
      const point = taskPoint(grid, x, y);
      if (!zTyped) form.z.value = point.at[2];
      view.overlay.pending = { clicked: [x, y], at: [x, y, Number(form.z.value)], refused: false };
      $("add-snap").textContent = point.free ? "" : point.note.replace(/^snapped.*?;?\s*/, "") || "not on free space here";
      view.requestDraw();
    });
  }
  form.z.addEventListener("input", () => {
    zTyped = true;
  });

  $("open-add").addEventListener("click", () => {
    zTyped = false;
    openAddForm(null, null);
  });
  $("add-close").addEventListener("click", closeAddForm);
  form.addEventListener("keydown", (e) => {
    if (e.key === "Escape") closeAddForm();
  });

  let nearest = null;
  $("add-use-nearest").addEventListener("click", () => {
    if (!nearest) return;
    const at = nearest.map(round2);
    form.x.value = at[0];
    form.y.value = at[1];
    form.z.value = at[2];
    view.overlay.pending = { clicked: view.overlay.pending?.clicked ?? at, at, refused: false };
    $("add-snap").textContent = "snapped to the nearest free point the server named";
    $("add-refusal").textContent = "";
    $("add-use-nearest").hidden = true;
    view.clearNotes();
    view.requestDraw();
    $("add-submit").focus();
  });

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const at = [Number(form.x.value), Number(form.y.value), Number(form.z.value)];
    const body = {
      id: form.taskid.value.trim(),
      location_m: at,
      dwell_s: Number(form.dwell.value),
      priority: Number(form.priority.value),
    };
    if (form.requires.value) body.requires = form.requires.value;
    $("add-submit").disabled = true;
    try {
      const task = await api("POST", "/api/tasks", body);
      putTask(task);
      closeAddForm();
      zTyped = false;
      view.clearNotes();
      select({ task: task.id });
    } catch (err) {
      $("add-refusal").textContent = refusalText(err);
      nearest = err instanceof ApiError ? err.nearestFree : null;
      $("add-use-nearest").hidden = !nearest;
      if (nearest) $("add-use-nearest").textContent = `Use nearest free point (${fmt.xyz(nearest)})`;
      view.overlay.pending = { clicked: view.overlay.pending?.clicked ?? at, at, refused: true };
      view.clearNotes();
      view.addNote(at[0], at[1], refusalText(err), { nearest, marksOnly: true });
      if (formAnchor && nearest) moveFormBeside(formAnchor, [view.toScreen(nearest[0], nearest[1])]);
    } finally {
      $("add-submit").disabled = false;
    }
  });

  // -- the selected task: move, change, cancel (the keyboard path of dragging) --------------
  const taskForm = $("task-panel");
  let taskNearest = null;

  function taskMessage(text, ok) {
    const el = $("task-refusal");
    el.textContent = text;
    el.classList.toggle("ok", ok);
    if (ok) $("task-use-nearest").hidden = true;
  }

  function taskRefused(e, at) {
    taskMessage(refusalText(e), false);
    taskNearest = e instanceof ApiError ? e.nearestFree : null;
    $("task-use-nearest").hidden = !taskNearest;
    if (taskNearest) $("task-use-nearest").textContent = `Use nearest free point (${fmt.xyz(taskNearest)})`;
    view.clearNotes();
    if (at) view.addNote(at[0], at[1], refusalText(e), { nearest: taskNearest });
  }

  taskForm.addEventListener("input", () => {
    taskForm.dataset.edited = "1";
  });

  taskForm.addEventListener("submit", async (e) => {
    e.preventDefault();
    const t = store.tasks.get(store.selectedTask);
    if (!t) return;
    const at = [Number(taskForm.x.value), Number(taskForm.y.value), Number(taskForm.z.value)];
    const body = {};
    if (at.some((v, i) => Math.abs(v - t.location_m[i]) > 1e-9)) body.location_m = at;
    if (Number(taskForm.dwell.value) !== t.dwell_s) body.dwell_s = Number(taskForm.dwell.value);
    if (Number(taskForm.priority.value) !== t.priority) body.priority = Number(taskForm.priority.value);
    if (!Object.keys(body).length) return taskMessage("nothing to change", true);
    try {
      const updated = await api("PATCH", `/api/tasks/${encodeURIComponent(t.id)}`, body);
      putTask(updated);
      delete taskForm.dataset.edited;
      view.clearNotes();
      taskMessage(`saved: ${fmt.xyz(updated.location_m)}, dwell ${updated.dwell_s} s, priority ${updated.priority}`, true);
    } catch (err) {
      taskRefused(err, body.location_m ?? t.location_m);
    }
  });

  $("task-use-nearest").addEventListener("click", () => {
    if (!taskNearest) return;
    const at = taskNearest.map(round2);
    taskForm.x.value = at[0];
    taskForm.y.value = at[1];
    taskForm.z.value = at[2];
    taskForm.dataset.edited = "1";
    $("task-use-nearest").hidden = true;
    $("task-save").focus();
  });

  $("task-cancel").addEventListener("click", async () => {
    const t = store.tasks.get(store.selectedTask);
    if (!t) return;
    try {
      const cancelled = await api("DELETE", `/api/tasks/${encodeURIComponent(t.id)}`);
      putTask(cancelled);
      taskMessage(`${t.id} cancelled`, true);
    } catch (err) {
      taskRefused(err, t.location_m);
    }
  });

  // -- agents ---------------------------------------------------------------------------------
  for (const b of document.querySelectorAll("[data-command]")) {
    b.addEventListener("click", async () => {
      const name = store.selectedAgent;
      const out = $("agent-refusal");
      if (!name) return;
      try {
        const r = await api("POST", `/api/agents/${encodeURIComponent(name)}/commands`, { command: b.dataset.command });
        out.textContent = r.detail;
        out.classList.add("ok");
      } catch (err) {
        out.textContent = refusalText(err);
        out.classList.remove("ok");
      }
    });
  }

  // -- the mission ----------------------------------------------------------------------------
  const abort = $("btn-abort");
  let abortTimer = null;
  for (const b of document.querySelectorAll("[data-action]")) {
    b.addEventListener("click", async () => {
      const action = b.dataset.action;
      if (action === "abort" && !abort.classList.contains("armed")) {
        // Two clicks: an abort sends the whole fleet home.
        abort.classList.add("armed");
        abort.textContent = "Confirm abort";
        abortTimer = setTimeout(disarm, 4000);
        return;
      }
      if (action === "abort") disarm();
      const out = $("mission-error");
      try {
        const r = await api("POST", `/api/mission/${action}`);
        out.textContent = "";
        store.mission = r.mission;
        emit("state", { tasksChanged: false });
      } catch (err) {
        out.textContent = `${action}: ${refusalText(err)}`;
      }
    });
  }
  function disarm() {
    clearTimeout(abortTimer);
    abort.classList.remove("armed");
    abort.textContent = "Abort";
  }

  return { openAddForm, taskPoint: (x, y) => taskPoint(grid, x, y) };
}

// The page around the map: the mission bar, the fleet, the selected agent and task, the task
// list, the event log and the report. Each part redraws from the store when it changes.

import { agentKind, agentStateText, colours } from "./palette.js";
import { byId, select, store } from "./store.js";
import { TreeView } from "./tree.js";

const $ = (id) => document.getElementById(id);

export const fmt = {
  s: (v) => (v === null || v === undefined ? "–" : `${v.toFixed(1)} s`),
  m: (v) => (v === null || v === undefined ? "–" : `${v.toFixed(1)} m`),
  xyz: (p) => p.map((c) => c.toFixed(1)).join(", "),
  pct: (v) => (v === null || v === undefined ? "–" : `${Math.round(v * 100)} %`),
};

function cell(tr, text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  tr.appendChild(td);
  return td;
}

function swatch(colour) {
  const s = document.createElement("span");
  s.className = "swatch";
  s.style.background = colour;
  s.setAttribute("aria-hidden", "true");
  return s;
}

// -- the mission bar ----------------------------------------------------------------------
export function renderMission() {
  const m = store.mission;
  if (!m) return;
  $("mission-name").textContent = m.name;
  const state = $("mission-state");
  const label = m.state === "paused" && !m.started ? "not started" : m.state;
  state.textContent = label;
  state.className = `badge ${m.state}`;
  $("mission-clock").textContent = fmt.s(m.t_s);
  const counts = $("mission-counts");
  const order = ["open", "queued", "executing", "finished", "cancelled", "assumed_done"];
  const parts = order.filter((s) => m.tasks[s]).map((s) => `${m.tasks[s]} ${s.replace("_", " ")}`);
  counts.textContent = parts.join(" · ") || "no tasks";
  const over = m.state === "finished" || m.state === "aborted";
  $("btn-start").disabled = m.started || over;
  $("btn-pause").disabled = !m.started || m.state !== "running";
  $("btn-resume").disabled = !m.started || m.state !== "paused";
  $("btn-abort").disabled = over;
}

export function renderLink() {
  const el = $("link-status");
  const age = (performance.now() - store.lastFrameAt) / 1000;
  let text;
  let cls;
  // The stream sends a state frame only when something changed: a mission that does not run
  // (not started, paused, over) is quiet, and that is no sign of a lost link.
  const m = store.mission;
  const quiet = m && (!m.started || m.state !== "running");
  if (store.link === "live" && store.frames && (age < 2.5 || quiet)) {
    text = "live";
    cls = "ok";
  } else if (store.link === "live") {
    text = store.frames ? `no news for ${age.toFixed(0)} s` : "waiting for the mission";
    cls = "stale";
  } else {
    text = store.link === "closed" ? "disconnected" : "reconnecting…";
    cls = "down";
  }
  if (el.textContent !== text) el.textContent = text;
  el.className = `link ${cls}`;
}

// -- the fleet ----------------------------------------------------------------------------
export function renderFleet() {
  const body = $("fleet").tBodies[0];
  const names = [...store.agents.keys()].sort(byId);
  if (body.rows.length !== names.length || [...body.rows].some((r, i) => r.dataset.name !== names[i])) {
    body.textContent = "";
    for (const name of names) {
      const tr = document.createElement("tr");
      tr.dataset.name = name;
      const td = document.createElement("td");
      const b = document.createElement("button");
      b.type = "button";
      b.className = "rowpick";
      b.textContent = name;
      b.setAttribute("aria-label", `Select agent ${name}`);
      td.append(swatch("#888"), b);
      tr.appendChild(td);
      for (let k = 0; k < 5; k++) cell(tr, "");
      tr.addEventListener("click", () => select({ agent: name }));
      body.appendChild(tr);
    }
  }
  const now = store.mission?.t_s ?? 0;
  for (const tr of body.rows) {
    const a = store.agents.get(tr.dataset.name);
    const c = tr.cells;
    c[0].firstChild.style.background = colours.agent[agentKind(a)];
    set(c[1], agentStateText(a));
    set(c[2], a.executing ?? (a.queue.length ? `(${a.queue[0]})` : ""));
    set(c[3], fmt.pct(a.battery));
    set(c[4], a.link ? "yes" : "no");
    set(c[5], `${Math.max(0, now - a.last_heard_s).toFixed(1)} s ago`);
    tr.setAttribute("aria-selected", String(store.selectedAgent === a.name));
  }
}

function set(node, text) {
  if (node.textContent !== text) node.textContent = text;
}

// -- the selected agent -------------------------------------------------------------------
let treeView = null;

export function renderAgent() {
  const a = store.agents.get(store.selectedAgent);
  $("agent-panel").hidden = !a;
  $("agent-title").textContent = a ? a.name : "(select one)";
  if (!a) return;
  treeView ??= new TreeView($("agent-tree"));
  const now = store.mission?.t_s ?? 0;
  const facts = [
    ["state", agentStateText(a)],
    ["position", `${fmt.xyz(a.position_m)} m`],
    ["heading", a.heading_deg === null ? "–" : `${a.heading_deg.toFixed(0)}° (from east)`],
    ["executing", a.executing ?? "nothing"],
    ["command", a.command ?? "none (in the auction)"],
    ["link", a.link ? "up" : "down"],
    ["battery", fmt.pct(a.battery)],
    ["last heard", `${fmt.s(a.last_heard_s)} (${Math.max(0, now - a.last_heard_s).toFixed(1)} s ago)`],
    ["flown", fmt.m(a.distance_m)],
    ["carries", a.capabilities?.length ? a.capabilities.join(", ") : "–"],
  ];
  const dl = $("agent-facts");
  if (dl.children.length !== facts.length * 2) {
    dl.textContent = "";
    for (const [k] of facts) {
      const dt = document.createElement("dt");
      dt.textContent = k;
      dl.append(dt, document.createElement("dd"));
    }
  }
  facts.forEach(([, v], i) => set(dl.children[2 * i + 1], v));
  const queue = $("agent-queue");
  const items = a.queue.map((id) => id);
  if (queue.dataset.items !== items.join(",")) {
    queue.dataset.items = items.join(",");
    queue.textContent = "";
    for (const id of items) {
      const li = document.createElement("li");
      const b = document.createElement("button");
      b.type = "button";
      b.className = "rowpick";
      b.textContent = id;
      b.addEventListener("click", () => select({ task: id }));
      li.appendChild(b);
      queue.appendChild(li);
    }
  }
  $("tree-type").textContent = a.tree_type ? `(${a.tree_type})` : "";
  treeView.show(a.tree);
}

// -- the selected task --------------------------------------------------------------------
let shownTask = null;

export function renderTask() {
  const t = store.tasks.get(store.selectedTask);
  const form = $("task-panel");
  form.hidden = !t;
  $("task-title").textContent = t ? t.id : "(select one)";
  if (!t) return;
  const started = !(t.status === "open" || t.status === "queued");
  const closed = t.status === "finished" || t.status === "cancelled" || t.status === "assumed_done";
  const facts = [
    ["status", t.status.replace("_", " ")],
    ["agent", t.agent ?? "–"],
    ["location", `${fmt.xyz(t.location_m)} m`],
    ["type", t.type],
    ["requires", t.requires ?? "–"],
    ["added", fmt.s(t.added_s)],
    ["assigned", fmt.s(t.assigned_s)],
    ["finished", fmt.s(t.finished_s)],
  ];
  const dl = $("task-facts");
  dl.textContent = "";
  for (const [k, v] of facts) {
    const dt = document.createElement("dt");
    dt.textContent = k;
    const dd = document.createElement("dd");
    dd.textContent = v;
    dl.append(dt, dd);
  }
  // The fields follow the task until the operator edits them.
  if (shownTask !== t.id || !form.contains(document.activeElement)) {
    if (shownTask !== t.id || !form.dataset.edited) {
      form.x.value = t.location_m[0];
      form.y.value = t.location_m[1];
      form.z.value = t.location_m[2];
      form.dwell.value = t.dwell_s;
      form.priority.value = t.priority;
      delete form.dataset.edited;
    }
  }
  if (shownTask !== t.id) {
    $("task-refusal").textContent = "";
    $("task-use-nearest").hidden = true;
  }
  shownTask = t.id;
  $("task-save").disabled = started;
  $("task-save").title = started ? "a task can be moved or changed only before it starts" : "";
  $("task-cancel").disabled = closed;
}

// -- the task list ------------------------------------------------------------------------
const LIST_LIMIT = 200;
const LIST_ORDER = { executing: 0, queued: 1, open: 2, assumed_done: 3, finished: 4, cancelled: 5 };

export function renderTaskList() {
  const body = $("tasks").tBodies[0];
  const find = $("task-filter").value.trim().toLowerCase();
  const status = $("task-status-filter").value;
  const all = [...store.tasks.values()];
  const shown = all
    .filter((t) => (!status || t.status === status) && (!find || t.id.toLowerCase().includes(find) || (t.agent ?? "").toLowerCase().includes(find)))
    .sort((a, b) => LIST_ORDER[a.status] - LIST_ORDER[b.status] || byId(a.id, b.id));
  $("tasks-count").textContent = `(${all.length})`;
  const rows = shown.slice(0, LIST_LIMIT);
  const frag = document.createDocumentFragment();
  for (const t of rows) {
    const tr = document.createElement("tr");
    tr.dataset.id = t.id;
    const td = document.createElement("td");
    const b = document.createElement("button");
    b.type = "button";
    b.className = "rowpick";
    b.textContent = t.id;
    b.setAttribute("aria-label", `Select task ${t.id}`);
    td.append(swatch(colours.task[t.status]), b);
    tr.appendChild(td);
    cell(tr, t.status.replace("_", " "));
    cell(tr, t.agent ?? "");
    cell(tr, fmt.xyz(t.location_m));
    tr.setAttribute("aria-selected", String(store.selectedTask === t.id));
    frag.appendChild(tr);
  }
  body.replaceChildren(frag);
  $("tasks-more").textContent =
    shown.length > LIST_LIMIT ? `… and ${shown.length - LIST_LIMIT} more: find or filter to narrow` : "";
}

export function wireTaskList() {
  $("tasks").tBodies[0].addEventListener("click", (e) => {
    const tr = e.target.closest("tr");
    if (tr) select({ task: tr.dataset.id });
  });
  $("task-filter").addEventListener("input", renderTaskList);
  $("task-status-filter").addEventListener("change", renderTaskList);
}

// -- the event log ------------------------------------------------------------------------
const LOG_ROWS = 300;
const CHATTY = new Set(["bid", "bids", "announced"]); // every round: shown on request
const OPERATOR = new Set(["task_added", "task_cancelled", "task_edited", "agent_command", "mission_paused", "mission_resumed", "mission_aborted"]);
const TROUBLE = new Set(["agent_failed", "agent_lost", "comm_lost", "preempted", "unassigned", "assumed_done", "reassigned", "finish_ignored"]);

function describe(e) {
  const d = e.data ?? {};
  switch (e.type) {
    case "awarded":
      return `${e.task} → ${e.agent}${d.position ? ` (queue #${d.position + 1})` : ""}`;
    case "bid":
      return `${e.agent}: ${Object.keys(d.bids ?? {}).length} bids, round ${d.round}`;
    case "announced":
      return `round ${d.round}: ${(d.tasks ?? []).length} tasks`;
    case "bids": {
      const best = Object.entries(d.best ?? {}).map(([a, [t, c]]) => `${a} ${t} (${c})`);
      return `round ${d.round}: ${d.bidders} agents, ${d.count} bids${best.length ? `; best ${best.join(", ")}` : ""}`;
    }
    case "task_added":
      return `${e.task} at ${fmt.xyz(d.location_m ?? [0, 0, 0])}`;
    case "agent_command":
    case "command":
      return `${e.agent}: ${d.command ?? ""}`;
    default: {
      const who = [e.task, e.agent].filter(Boolean).join(" · ");
      const rest = Object.entries(d)
        .filter(([, v]) => typeof v !== "object")
        .map(([k, v]) => `${k} ${v}`)
        .join(", ");
      return [who, rest].filter(Boolean).join(" — ");
    }
  }
}

function eventRow(e) {
  const li = document.createElement("li");
  li.dataset.type = e.type;
  if (OPERATOR.has(e.type)) li.className = "operator";
  if (TROUBLE.has(e.type)) li.className = "trouble";
  const t = document.createElement("span");
  t.className = "t";
  t.textContent = e.t_s.toFixed(1);
  const ty = document.createElement("span");
  ty.className = "ty";
  ty.textContent = e.type.replace(/_/g, " ");
  li.append(t, ty, ` ${describe(e)}`);
  return li;
}

let pendingEvents = [];

export function queueEvent(e) {
  pendingEvents.push(e);
}

export function flushEvents(all = false) {
  const list = $("events");
  const bids = $("show-bids").checked;
  const batch = all ? store.events : pendingEvents;
  pendingEvents = [];
  if (all) list.textContent = "";
  const frag = document.createDocumentFragment();
  for (let i = batch.length - 1; i >= 0 && frag.childNodes.length < LOG_ROWS; i--) {
    const e = batch[i];
    if (!bids && CHATTY.has(e.type)) continue;
    frag.appendChild(eventRow(e));
  }
  list.prepend(frag);
  while (list.childNodes.length > LOG_ROWS) list.lastChild.remove();
}

// -- the report so far --------------------------------------------------------------------
function table(caption, head, rows) {
  const t = document.createElement("table");
  t.className = "list";
  const c = t.createCaption();
  c.textContent = caption;
  const h = t.createTHead().insertRow();
  for (const name of head) {
    const th = document.createElement("th");
    th.scope = "col";
    th.textContent = name;
    h.appendChild(th);
  }
  const b = t.createTBody();
  for (const r of rows) {
    const tr = b.insertRow();
    for (const v of r) tr.insertCell().textContent = v;
  }
  return t;
}

export function renderReport(report) {
  const done = report.tasks.filter((t) => t.status === "finished" || t.status === "assumed_done").length;
  const box = $("report");
  box.replaceChildren(
    table("Mission", ["duration", "distance to tasks", "total distance", "agents", "tasks done", "rounds", "bytes"], [
      [fmt.s(report.duration_s), fmt.m(report.distance_to_tasks_m), fmt.m(report.total_distance_m), String(report.agents.length), `${done}/${report.tasks.length}`, String(report.rounds), String(report.bytes_exchanged)],
    ]),
    table("Agents", ["agent", "distance", "tasks", "failed"], report.agents.map((a) => [a.name, fmt.m(a.distance_m), a.tasks.join(" "), a.failed ? "yes" : ""])),
    table(
      "Tasks",
      ["task", "added", "finished", "execution", "agent", "status"],
      report.tasks.map((t) => [t.id, fmt.s(t.added_s), fmt.s(t.finished_s), fmt.s(t.execution_s), t.agent ?? "", t.status.replace("_", " ")]),
    ),
  );
}

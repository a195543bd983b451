// What the page knows of the mission: filled from GET /api/map and /api/trails once, then from
// the live event stream (GET /api/events/stream?live=true): events, and state frames with the
// mission, every agent and the tasks that changed.

import { api, streamUrl } from "./api.js";

const MAX_EVENTS = 2000; // kept in memory; the log shows the newest
const MAX_TRAIL = 20000; // points per agent before a trail is thinned
const TRAIL_STEP_M = 0.25;

export const store = {
  map: null,
  mission: null,
  agents: new Map(), // name -> the agent as GET /api/agents has it
  agentIndex: new Map(), // name -> a stable index (its trail colour)
  trails: new Map(), // name -> [[x, y, z], ...]
  tasks: new Map(), // id -> the task as GET /api/tasks has it
  taskRev: 0, // one more at every change of a task (the map caches its task layer on it)
  events: [], // oldest first
  selectedAgent: null,
  selectedTask: null,
  link: "connecting", // connecting | live | reconnecting
  lastFrameAt: 0, // performance.now() of the last state frame
  frames: 0,
  ingestMs: [], // how long each state frame took to take in (the scale benchmark reads it)
};

const listeners = new Map();

export function on(kind, fn) {
  if (!listeners.has(kind)) listeners.set(kind, []);
  listeners.get(kind).push(fn);
}

export function emit(kind, detail) {
  for (const fn of listeners.get(kind) ?? []) fn(detail);
}

function thin(trail) {
  return trail.filter((_, i) => i % 2 === 0 || i === trail.length - 1);
}

export function ingestState(frame) {
  const t0 = performance.now();
  store.mission = frame.mission;
  const names = new Set();
  for (const a of frame.agents) {
    names.add(a.name);
    if (!store.agentIndex.has(a.name)) store.agentIndex.set(a.name, store.agentIndex.size);
    store.agents.set(a.name, a);
    let trail = store.trails.get(a.name);
    if (!trail) store.trails.set(a.name, (trail = []));
    const last = trail[trail.length - 1];
    const p = a.position_m;
    if (!last || Math.hypot(p[0] - last[0], p[1] - last[1], p[2] - last[2]) >= TRAIL_STEP_M) {
      trail.push(p);
      if (trail.length > MAX_TRAIL) store.trails.set(a.name, thin(trail));
    }
  }
  for (const name of store.agents.keys()) if (!names.has(name)) store.agents.delete(name);
  if (frame.reset) store.tasks.clear();
  for (const t of frame.tasks) store.tasks.set(t.id, t);
  if (frame.reset || frame.tasks.length) store.taskRev += 1;
  store.lastFrameAt = performance.now();
  store.frames += 1;
  emit("state", { tasksChanged: frame.reset || frame.tasks.length > 0, reset: frame.reset });
  store.ingestMs.push(performance.now() - t0);
  if (store.ingestMs.length > 5000) store.ingestMs.splice(0, 2500);
}

function ingestEvent(event) {
  store.events.push(event);
  if (store.events.length > MAX_EVENTS) store.events.splice(0, store.events.length - MAX_EVENTS);
  emit("event", event);
}

async function loadTrails() {
  try {
    const trails = await api("GET", `/api/trails?step_m=${TRAIL_STEP_M}`);
    for (const [name, trail] of Object.entries(trails)) {
      // What the stream brought since stays at the end.
      const seen = store.trails.get(name) ?? [];
      store.trails.set(name, trail.concat(seen.slice(-2)));
    }
    emit("trails");
  } catch (e) {
    emit("notice", `trails: ${e.message}`);
  }
}

function setLink(state) {
  store.link = state;
  emit("link", state);
}

// Open the stream. It starts at the last few hundred events (the log) and goes on from there;
// the browser reconnects by itself with Last-Event-ID, and the first state frame after a
// reconnection carries every task again (reset).
export function connect({ backlog = 500 } = {}) {
  const since = Math.max(0, (store.mission?.last_event ?? 0) - backlog);
  const source = new EventSource(streamUrl(since));
  let wasDown = false;
  source.onopen = () => {
    setLink("live");
    if (wasDown) loadTrails();
    wasDown = false;
  };
  source.onerror = () => {
    wasDown = true;
    setLink(source.readyState === EventSource.CLOSED ? "closed" : "reconnecting");
  };
  source.onmessage = (m) => ingestEvent(JSON.parse(m.data));
  source.addEventListener("state", (m) => ingestState(JSON.parse(m.data)));
  loadTrails();
  return source;
}

export async function loadStatic() {
  const [map, mission] = await Promise.all([api("GET", "/api/map"), api("GET", "/api/mission")]);
  store.map = map;
  store.mission = mission;
  emit("map", map);
  return { map, mission };
}

// A task as the API answered a command about it, before the stream brings it.
export function putTask(task) {
  store.tasks.set(task.id, task);
  store.taskRev += 1;
  emit("state", { tasksChanged: true });
}

export function select({ agent, task } = {}) {
  if (agent !== undefined) store.selectedAgent = agent;
  if (task !== undefined) store.selectedTask = task;
  emit("selection");
}

// Natural order of ids: T2 before T10.
const collator = new Intl.Collator(undefined, { numeric: true });
export const byId = (a, b) => collator.compare(a, b);

export function nextTaskId(prefix = "P") {
  let n = 1;
  while (store.tasks.has(`${prefix}${n}`)) n += 1;
  return `${prefix}${n}`;
}

export function fleetCapabilities() {
  const all = new Set();
  for (const a of store.agents.values()) for (const c of a.capabilities ?? []) all.add(c);
  return [...all].sort();
}

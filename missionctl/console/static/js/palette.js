// Colours come from console.css (one place for the page and the canvas), read once at start.

const css = getComputedStyle(document.documentElement);
const v = (name) => css.getPropertyValue(name).trim();

export const TASK_STATUSES = ["open", "queued", "executing", "finished", "cancelled", "assumed_done"];
export const AGENT_KINDS = ["idle", "flying", "dwelling", "returning", "holding", "landed", "lost", "failed"];
export const BT_STATUSES = ["SUCCESS", "FAILURE", "RUNNING", "INVALID"];

export const colours = {
  free: v("--free"),
  freeHigh: v("--free-high"),
  rock: v("--rock"),
  unknown: v("--unknown"),
  grid: v("--grid"),
  gridMajor: v("--grid-major"),
  snap: v("--snap"),
  refusal: v("--refusal"),
  task: Object.fromEntries(TASK_STATUSES.map((s) => [s, v(`--task-${s}`)])),
  agent: Object.fromEntries(AGENT_KINDS.map((k) => [k, v(`--agent-${k}`)])),
  bt: Object.fromEntries(BT_STATUSES.map((s) => [s, v(`--bt-${s}`)])),
};

// The agent's state as the coordinator reports it (mission/agent.py: MissionAgent.state), in
// the legend's words. A lost agent is lost whatever it last said.
const KIND_OF_STATE = {
  failed: "failed",
  holding: "holding",
  inspecting: "dwelling",
  "to task": "flying",
  "taking off": "flying",
  returning: "returning",
  landing: "returning",
  hovering: "idle",
  landed: "landed",
};

export function agentKind(agent) {
  if (agent.lost) return "lost";
  return KIND_OF_STATE[agent.state] ?? "landed";
}

export function agentStateText(agent) {
  if (agent.lost) return `lost (last: ${agent.state})`;
  if (agent.state === "inspecting") return "dwelling";
  if (agent.state === "hovering") return "idle";
  return agent.state;
}

// Trails: one hue per agent, so that crossing paths stay apart (the marker shows the state).
const TRAIL_HUES = [210, 28, 140, 280, 350, 60, 180, 320, 100, 240];
export function trailColour(index, alpha = 0.55) {
  const hue = TRAIL_HUES[index % TRAIL_HUES.length] + 7 * Math.floor(index / TRAIL_HUES.length);
  return `hsla(${hue % 360}, 70%, 42%, ${alpha})`;
}

export function hexToRgb(hex) {
  const h = hex.replace("#", "");
  const n = parseInt(h.length === 3 ? h.replace(/./g, (c) => c + c) : h, 16);
  return [(n >> 16) & 255, (n >> 8) & 255, n & 255];
}

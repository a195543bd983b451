// An agent's live behaviour tree, drawn as Groot draws one: a box per node, its border and
// tint the colour of its last status (success green, failure red, running orange, idle grey),
// with the control nodes' symbols (? Fallback, → Sequence). Laid out left to right: depth
// across, pre-order down. Rebuilt only when the tree's shape changes; otherwise recoloured.

import { colours } from "./palette.js";

const SVG = "http://www.w3.org/2000/svg";
const ROW = 22;
const INDENT = 18;
const BOX_H = 17;
const SYMBOL = { Fallback: "?", Sequence: "→", Action: "", Condition: "" };

function el(name, attrs, parent) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

function tint(hex, alpha) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255}, ${(n >> 8) & 255}, ${n & 255}, ${alpha})`;
}

export class TreeView {
  constructor(container) {
    this.container = container;
    this.shape = null;
    this.boxes = [];
  }

  show(nodes) {
    const shape = nodes.map((n) => `${n.depth}:${n.type}:${n.name}`).join("|");
    if (shape !== this.shape) this.build(nodes, shape);
    nodes.forEach((n, i) => {
      const box = this.boxes[i];
      if (box.status === n.status) return;
      box.status = n.status;
      const c = colours.bt[n.status] ?? colours.bt.INVALID;
      box.rect.setAttribute("stroke", c);
      box.rect.setAttribute("fill", tint(c, n.status === "INVALID" ? 0.12 : 0.28));
      box.group.setAttribute("aria-label", `${n.type} ${n.name}: ${statusWord(n.status)}`);
      box.group.dataset.status = n.status;
    });
  }

  build(nodes, shape) {
    this.shape = shape;
    this.container.textContent = "";
    this.boxes = [];
    if (!nodes.length) {
      this.container.textContent = "no tree heard yet";
      return;
    }
    const ctx = document.createElement("canvas").getContext("2d");
    ctx.font = "11px system-ui, sans-serif";
    const widths = nodes.map((n) => ctx.measureText(n.name).width + (SYMBOL[n.type] ? 22 : 12));
    const width = Math.max(...nodes.map((n, i) => 6 + n.depth * INDENT + widths[i])) + 8;
    const svg = el("svg", { width, height: nodes.length * ROW + 4, role: "presentation" }, this.container);
    // Edges first: an elbow from each parent's left edge down to its child.
    const parents = [];
    nodes.forEach((n, i) => {
      parents.length = n.depth;
      const p = parents[n.depth - 1];
      if (p !== undefined) {
        const px = 4 + nodes[p].depth * INDENT + 7;
        const py = p * ROW + 2 + BOX_H;
        const cy = i * ROW + 2 + BOX_H / 2;
        el("path", { d: `M${px},${py} V${cy} H${4 + n.depth * INDENT}`, class: "edge" }, svg);
      }
      parents[n.depth] = i;
    });
    nodes.forEach((n, i) => {
      const x = 4 + n.depth * INDENT;
      const y = i * ROW + 2;
      const group = el("g", { role: "treeitem", "aria-level": n.depth + 1 }, svg);
      const round = n.type === "Condition" ? BOX_H / 2 : 3; // conditions are pills, as in Groot
      const rect = el("rect", { x, y, width: widths[i], height: BOX_H, rx: round, "stroke-width": 2 }, group);
      let tx = x + 6;
      if (SYMBOL[n.type]) {
        const s = el("text", { x: x + 5, y: y + 12.5, "font-weight": "bold" }, group);
        s.textContent = SYMBOL[n.type];
        tx = x + 18;
      }
      const t = el("text", { x: tx, y: y + 12.5 }, group);
      t.textContent = n.name;
      if (n.type === "Action") t.setAttribute("font-weight", "600");
      const title = el("title", {}, group);
      title.textContent = `${n.type}: ${n.name}`;
      this.boxes.push({ rect, group, status: null });
    });
  }
}

function statusWord(s) {
  return { SUCCESS: "success", FAILURE: "failure", RUNNING: "running", INVALID: "idle" }[s] ?? s;
}

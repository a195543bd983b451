// The map canvas: the mine from above (or one level), a metre grid, trails, tasks and agents.
// World x east and y north in metres; the screen's y grows down. Draws only when something
// changed, at most once per animation frame.

import { FREE, UNKNOWN } from "./grid.js";
import { agentKind, colours, hexToRgb, trailColour } from "./palette.js";
import { store } from "./store.js";

const TASK_R = 6; // px
const LEVEL_BAND_M = 2.5; // tasks and agents this close to a slice's height belong to its level
const AGENT_R = 9; // px
const MIN_SCALE = 0.2; // px per metre
const MAX_SCALE = 80;

export class MapView {
  constructor(canvas, grid) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.grid = grid;
    this.scale = 4; // px per metre
    this.cx = 0; // world point at the canvas centre
    this.cy = 0;
    this.dirty = true;
    this.overlay = { pending: null, drag: null, hover: null };
    this.notes = []; // refusals pinned to a place: {x, y, text, el}
    this.drawMs = []; // the duration of each draw (the scale benchmark reads it)
    this.frameGaps = []; // ms between consecutive draws while drawing continuously
    this._lastDrawAt = 0;
    this.base = document.createElement("canvas");
    this.renderBase();
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
    this.fit();
    const loop = () => {
      if (this.dirty) this.draw();
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  // -- the view ---------------------------------------------------------------------------
  resize() {
    const dpr = window.devicePixelRatio || 1;
    const r = this.canvas.getBoundingClientRect();
    this.width = Math.max(1, r.width);
    this.height = Math.max(1, r.height);
    this.canvas.width = Math.round(this.width * dpr);
    this.canvas.height = Math.round(this.height * dpr);
    this.dpr = dpr;
    this.requestDraw();
  }

  fit() {
    const g = this.grid;
    const w = g.max[0] - g.min[0];
    const h = g.max[1] - g.min[1];
    this.scale = clamp(Math.min(this.width / (w * 1.04), (this.height - 70) / (h * 1.04)), MIN_SCALE, MAX_SCALE);
    this.cx = (g.min[0] + g.max[0]) / 2;
    this.cy = (g.min[1] + g.max[1]) / 2;
    this.requestDraw();
  }

  zoomAt(factor, sx = this.width / 2, sy = this.height / 2) {
    const [wx, wy] = this.toWorld(sx, sy);
    this.scale = clamp(this.scale * factor, MIN_SCALE, MAX_SCALE);
    // Keep the world point under the pointer where it was.
    this.cx = wx - (sx - this.width / 2) / this.scale;
    this.cy = wy + (sy - this.height / 2) / this.scale;
    this.requestDraw();
  }

  panBy(dx, dy) {
    this.cx -= dx / this.scale;
    this.cy += dy / this.scale;
    this.requestDraw();
  }

  toScreen(x, y) {
    return [(x - this.cx) * this.scale + this.width / 2, this.height / 2 - (y - this.cy) * this.scale];
  }

  toWorld(sx, sy) {
    return [(sx - this.width / 2) / this.scale + this.cx, (this.height / 2 - sy) / this.scale + this.cy];
  }

  requestDraw() {
    this.dirty = true;
  }

  // -- the mine, one pixel per column ----------------------------------------------------
  renderBase() {
    const g = this.grid;
    const view = g.view;
    this.base.width = g.nx;
    this.base.height = g.ny;
    const bctx = this.base.getContext("2d");
    const img = bctx.createImageData(g.nx, g.ny);
    const free = hexToRgb(colours.free);
    const high = hexToRgb(colours.freeHigh);
    const rock = hexToRgb(colours.rock);
    const unknown = hexToRgb(colours.unknown);
    // Free space shaded by its floor height (levels stand apart) and darker by the walls.
    let lo = Infinity;
    let hi = -Infinity;
    for (let k = 0; k < view.floor.length; k++) {
      const f = view.floor[k];
      if (!Number.isNaN(f)) {
        lo = Math.min(lo, f);
        hi = Math.max(hi, f);
      }
    }
    const span = hi > lo ? hi - lo : 1;
    const { nx, ny } = g;
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        const k = j * nx + i;
        const o = ((ny - 1 - j) * nx + i) * 4; // image row 0 is the map's north edge
        const code = view.code[k];
        let c;
        if (code === FREE) {
          const t = hi > lo ? (view.floor[k] - lo) / span : 0;
          let walls = 0;
          if (i > 0 && view.code[k - 1] !== FREE) walls++;
          if (i < nx - 1 && view.code[k + 1] !== FREE) walls++;
          if (j > 0 && view.code[k - nx] !== FREE) walls++;
          if (j < ny - 1 && view.code[k + nx] !== FREE) walls++;
          const shade = 1 - 0.07 * walls;
          c = [0, 1, 2].map((n) => (free[n] + (high[n] - free[n]) * t) * shade);
        } else if (code === UNKNOWN) {
          // Hatched, so that unknown reads as unknown and not as a colour of rock.
          c = (i + j) % 4 < 2 ? unknown : unknown.map((n) => n * 0.82);
        } else {
          c = rock;
        }
        img.data[o] = c[0];
        img.data[o + 1] = c[1];
        img.data[o + 2] = c[2];
        img.data[o + 3] = 255;
      }
    }
    bctx.putImageData(img, 0, 0);
    this.requestDraw();
  }

  // -- drawing ----------------------------------------------------------------------------
  draw() {
    const t0 = performance.now();
    if (this._lastDrawAt) this.frameGaps.push(t0 - this._lastDrawAt);
    this._lastDrawAt = t0;
    this.dirty = false;
    const ctx = this.ctx;
    const g = this.grid;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.fillStyle = "#1b1e23";
    ctx.fillRect(0, 0, this.width, this.height);
    const [x0, y0] = this.toScreen(g.min[0], g.max[1]);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(this.base, x0, y0, g.nx * g.res * this.scale, g.ny * g.res * this.scale);
    this.drawGrid();
    this.drawTrails();
    this.drawTaskLines();
    this.drawTaskLayer();
    this.drawAgents();
    this.drawOverlay();
    this.placeNotes();
    this.drawMs.push(performance.now() - t0);
    if (this.drawMs.length > 5000) this.drawMs.splice(0, 2500);
    if (this.frameGaps.length > 5000) this.frameGaps.splice(0, 2500);
  }

  drawGrid() {
    const ctx = this.ctx;
    const g = this.grid;
    const minor = this.scale >= 6 ? 1 : this.scale >= 1.5 ? 5 : 10;
    const major = minor === 1 ? 10 : minor === 5 ? 50 : 100;
    const [wx0, wy1] = this.toWorld(0, 0);
    const [wx1, wy0] = this.toWorld(this.width, this.height);
    const xa = Math.max(g.min[0], wx0);
    const xb = Math.min(g.max[0], wx1);
    const ya = Math.max(g.min[1], wy0);
    const yb = Math.min(g.max[1], wy1);
    if (xa >= xb || ya >= yb) return;
    ctx.lineWidth = 1;
    for (const [step, style] of [
      [minor, colours.grid],
      [major, colours.gridMajor],
    ]) {
      ctx.strokeStyle = style;
      ctx.beginPath();
      for (let x = Math.ceil(xa / step) * step; x <= xb; x += step) {
        const [sx] = this.toScreen(x, 0);
        ctx.moveTo(Math.round(sx) + 0.5, this.toScreen(0, yb)[1]);
        ctx.lineTo(Math.round(sx) + 0.5, this.toScreen(0, ya)[1]);
      }
      for (let y = Math.ceil(ya / step) * step; y <= yb; y += step) {
        const [, sy] = this.toScreen(0, y);
        ctx.moveTo(this.toScreen(xa, 0)[0], Math.round(sy) + 0.5);
        ctx.lineTo(this.toScreen(xb, 0)[0], Math.round(sy) + 0.5);
      }
      ctx.stroke();
    }
    // Metre labels along the map's edges, on the major lines.
    ctx.fillStyle = "rgba(230, 237, 243, 0.85)";
    ctx.font = "10px system-ui, sans-serif";
    ctx.textBaseline = "top";
    const [, syTop] = this.toScreen(0, yb);
    for (let x = Math.ceil(xa / major) * major; x <= xb; x += major) {
      const [sx] = this.toScreen(x, 0);
      ctx.fillText(`${x} m`, sx + 2, Math.max(syTop - 12, 44));
    }
    const [sxLeft] = this.toScreen(xa, 0);
    ctx.textBaseline = "middle";
    for (let y = Math.ceil(ya / major) * major; y <= yb; y += major) {
      const [, sy] = this.toScreen(0, y);
      ctx.fillText(`${y} m`, Math.max(sxLeft - 30, 2), sy);
    }
  }

  // Whether height z belongs to the level on show (always, seen from above).
  onLevel(z) {
    return this.grid.layer === null || Math.abs(z - this.grid.view.z) <= LEVEL_BAND_M;
  }

  drawTrails() {
    const ctx = this.ctx;
    // Each agent's home: a small square in its trail's colour.
    for (const a of store.agents.values()) {
      if (!a.home_m) continue;
      const [hx, hy] = this.toScreen(a.home_m[0], a.home_m[1]);
      ctx.strokeStyle = trailColour(store.agentIndex.get(a.name) ?? 0, 0.9);
      ctx.lineWidth = 2;
      ctx.strokeRect(Math.round(hx) - 4.5, Math.round(hy) - 4.5, 9, 9);
    }
    ctx.lineWidth = 2;
    ctx.lineJoin = "round";
    for (const [name, trail] of store.trails) {
      if (trail.length < 2) continue;
      const index = store.agentIndex.get(name) ?? 0;
      const selected = store.selectedAgent === name;
      ctx.strokeStyle = trailColour(index, selected ? 0.9 : 0.5);
      ctx.lineWidth = selected ? 3 : 2;
      ctx.beginPath();
      let [px, py] = this.toScreen(trail[0][0], trail[0][1]);
      ctx.moveTo(px, py);
      for (let n = 1; n < trail.length; n++) {
        const [sx, sy] = this.toScreen(trail[n][0], trail[n][1]);
        // Skip points closer than a pixel: a long trail at low zoom stays cheap.
        if (Math.abs(sx - px) + Math.abs(sy - py) < 1 && n < trail.length - 1) continue;
        ctx.lineTo(sx, sy);
        px = sx;
        py = sy;
      }
      ctx.stroke();
    }
  }

  drawTaskLines() {
    const ctx = this.ctx;
    for (const a of store.agents.values()) {
      const selected = store.selectedAgent === a.name;
      const chain = [];
      if (a.executing && store.tasks.has(a.executing)) chain.push(store.tasks.get(a.executing));
      if (selected) for (const id of a.queue) if (store.tasks.has(id)) chain.push(store.tasks.get(id));
      if (!chain.length) continue;
      const colour = colours.agent[agentKind(a)];
      let [px, py] = this.toScreen(a.position_m[0], a.position_m[1]);
      chain.forEach((t, n) => {
        const [sx, sy] = this.toScreen(t.location_m[0], t.location_m[1]);
        ctx.strokeStyle = colour;
        ctx.globalAlpha = n === 0 && a.executing ? 0.95 : 0.7;
        ctx.lineWidth = n === 0 && a.executing ? 2 : 1.5;
        ctx.setLineDash(n === 0 && a.executing ? [] : [5, 4]);
        ctx.beginPath();
        ctx.moveTo(px, py);
        ctx.lineTo(sx, sy);
        ctx.stroke();
        px = sx;
        py = sy;
      });
      ctx.setLineDash([]);
      ctx.globalAlpha = 1;
    }
  }

  // The tasks change a few times a second at most, the view every frame while the operator pans:
  // they are drawn into a layer a margin larger than the canvas, copied with an offset, and
  // redrawn only when they, the selection, the zoom or a large pan change it.
  drawTaskLayer() {
    const margin = 256;
    const sel = store.agents.get(store.selectedAgent);
    const dragged = this.overlay.drag?.task ?? "";
    const key = [store.taskRev, this.grid.layer, store.selectedTask, sel ? sel.queue.join(",") : "", dragged, this.scale, this.dpr, this.width, this.height].join("|");
    let layer = this.taskLayer;
    let dx = 0;
    let dy = 0;
    if (layer) [dx, dy] = this.toScreen(layer.cx, layer.cy).map((v, i) => v - (i ? this.height : this.width) / 2);
    if (!layer || layer.key !== key || Math.abs(dx) > margin || Math.abs(dy) > margin) {
      layer ??= this.taskLayer = { canvas: document.createElement("canvas") };
      layer.canvas.width = Math.round((this.width + 2 * margin) * this.dpr);
      layer.canvas.height = Math.round((this.height + 2 * margin) * this.dpr);
      const g = layer.canvas.getContext("2d");
      g.setTransform(this.dpr, 0, 0, this.dpr, margin * this.dpr, margin * this.dpr);
      const screen = this.ctx;
      this.ctx = g;
      try {
        this.drawTasks(margin, dragged);
      } finally {
        this.ctx = screen;
      }
      Object.assign(layer, { key, cx: this.cx, cy: this.cy });
      dx = dy = 0;
    }
    this.ctx.drawImage(layer.canvas, dx - margin, dy - margin, this.width + 2 * margin, this.height + 2 * margin);
    if (dragged && store.tasks.has(dragged)) {
      const t = store.tasks.get(dragged);
      const [sx, sy] = this.toScreen(...this.overlay.drag.at);
      const half = TASK_R + 3;
      this.ctx.drawImage(marker(t.status, this.dpr), Math.round(sx) - half, Math.round(sy) - half, 2 * half, 2 * half);
      label(this.ctx, t.id, sx + TASK_R + 3, sy, "#1f2328", TASK_FONT, this.dpr);
    }
  }

  drawTasks(margin, skip) {
    const ctx = this.ctx;
    const queueOrder = new Map();
    const sel = store.agents.get(store.selectedAgent);
    if (sel) sel.queue.forEach((id, n) => queueOrder.set(id, n + 1));
    // Each status's marker is drawn once into a bitmap, then copied: one call per task.
    const visible = [];
    const lo = -margin - 20;
    for (const t of store.tasks.values()) {
      if (t.id === skip) continue;
      const [sx, sy] = this.toScreen(t.location_m[0], t.location_m[1]);
      if (sx < lo || sy < lo || sx > this.width - lo || sy > this.height - lo) continue;
      visible.push([t, sx, sy]);
    }
    // Tasks to do are drawn over those done with.
    visible.sort((a, b) => STATUS_Z[a[0].status] - STATUS_Z[b[0].status]);
    const half = TASK_R + 3;
    for (const [t, sx, sy] of visible) {
      ctx.globalAlpha = this.onLevel(t.location_m[2]) ? 1 : 0.3;
      ctx.drawImage(marker(t.status, this.dpr), Math.round(sx) - half, Math.round(sy) - half, 2 * half, 2 * half);
    }
    ctx.globalAlpha = 1;
    // Ids where there is room for them (one per cell of the screen), the selected task's and
    // its agent's queue always; tasks to do before those done with.
    const labels = new Set();
    ctx.font = "bold 10px system-ui, sans-serif";
    ctx.textBaseline = "middle";
    for (let k = visible.length - 1; k >= 0; k--) {
      const [t, sx, sy] = visible[k];
      const n = queueOrder.get(t.id);
      const selected = store.selectedTask === t.id;
      if (selected) {
        ctx.strokeStyle = "#1c7ed6";
        ctx.lineWidth = 2;
        ctx.beginPath();
        ctx.arc(sx, sy, TASK_R + 5, 0, 2 * Math.PI);
        ctx.stroke();
      }
      if (n !== undefined) {
        ctx.fillStyle = "#212529";
        ctx.beginPath();
        ctx.arc(sx + TASK_R + 5, sy - TASK_R - 3, 7, 0, 2 * Math.PI);
        ctx.fill();
        ctx.fillStyle = "#fff";
        ctx.textAlign = "center";
        ctx.fillText(String(n), sx + TASK_R + 5, sy - TASK_R - 3);
        ctx.textAlign = "left";
      }
      const cell = Math.round(sx / 56) * 4096 + Math.round(sy / 16);
      if (!labels.has(cell) || selected || n !== undefined) {
        labels.add(cell);
        const closed = STATUS_Z[t.status] < 3;
        label(ctx, t.id, sx + TASK_R + 3, sy + (n !== undefined ? 7 : 0), closed ? "#495057" : "#1f2328", TASK_FONT, this.dpr);
      }
    }
  }

  drawAgents() {
    const ctx = this.ctx;
    const labels = []; // [x, y] of the names drawn: agents side by side get theirs stacked
    for (const a of store.agents.values()) {
      const [sx, sy] = this.toScreen(a.position_m[0], a.position_m[1]);
      const kind = agentKind(a);
      const colour = colours.agent[kind];
      if (store.selectedAgent === a.name) {
        ctx.fillStyle = "rgba(28, 126, 214, 0.22)";
        ctx.beginPath();
        ctx.arc(sx, sy, AGENT_R + 7, 0, 2 * Math.PI);
        ctx.fill();
      }
      ctx.save();
      ctx.globalAlpha = this.onLevel(a.position_m[2]) ? 1 : 0.35;
      ctx.translate(sx, sy);
      ctx.beginPath();
      if (a.heading_deg === null || a.heading_deg === undefined) {
        ctx.arc(0, 0, AGENT_R - 2, 0, 2 * Math.PI);
      } else {
        // A dart pointing where the agent heads (ENU: counter-clockwise from east; the
        // screen's y points down, so the angle turns the other way).
        ctx.rotate((-a.heading_deg * Math.PI) / 180);
        ctx.moveTo(AGENT_R + 2, 0);
        ctx.lineTo(-AGENT_R + 1, AGENT_R - 2);
        ctx.lineTo(-AGENT_R / 2 + 1, 0);
        ctx.lineTo(-AGENT_R + 1, -AGENT_R + 2);
        ctx.closePath();
      }
      ctx.fillStyle = colour;
      ctx.fill();
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#ffffff";
      ctx.stroke();
      ctx.restore();
      if (kind === "lost") {
        ctx.setLineDash([3, 3]);
        ctx.strokeStyle = colour;
        ctx.lineWidth = 2;
        ctx.beginPath();
        ctx.arc(sx, sy, AGENT_R + 4, 0, 2 * Math.PI);
        ctx.stroke();
        ctx.setLineDash([]);
      } else if (kind === "failed") {
        ctx.strokeStyle = colour;
        ctx.lineWidth = 3;
        ctx.beginPath();
        ctx.moveTo(sx - 7, sy - 7);
        ctx.lineTo(sx + 7, sy + 7);
        ctx.moveTo(sx + 7, sy - 7);
        ctx.lineTo(sx - 7, sy + 7);
        ctx.stroke();
      }
      let ly = sy - AGENT_R;
      for (let k = 0; k < 6 && labels.some(([x, y]) => Math.abs(x - sx) < 44 && Math.abs(y - ly) < 13); k++) {
        ly += 13;
      }
      labels.push([sx, ly]);
      label(ctx, a.name, sx + AGENT_R + 3, ly, "#0b1d33", AGENT_FONT, this.dpr);
    }
  }

  drawOverlay() {
    const ctx = this.ctx;
    const p = this.overlay.pending;
    if (p) {
      const [cx, cy] = this.toScreen(p.clicked[0], p.clicked[1]);
      const [tx, ty] = this.toScreen(p.at[0], p.at[1]);
      const moved = Math.hypot(cx - tx, cy - ty) > 1;
      if (moved) {
        // The snap: from where the operator clicked to the point the task will have.
        snapLine(ctx, cx, cy, tx, ty, 2);
        cross(ctx, cx, cy, p.refused ? colours.refusal : colours.snap);
      }
      ctx.strokeStyle = p.refused && !moved ? colours.refusal : colours.snap;
      ctx.lineWidth = 2.5;
      ctx.beginPath();
      ctx.arc(tx, ty, TASK_R + 3, 0, 2 * Math.PI);
      ctx.stroke();
      ctx.beginPath();
      ctx.moveTo(tx - 12, ty);
      ctx.lineTo(tx + 12, ty);
      ctx.moveTo(tx, ty - 12);
      ctx.lineTo(tx, ty + 12);
      ctx.lineWidth = 1;
      ctx.stroke();
    }
    const d = this.overlay.drag;
    if (d) {
      const [ox, oy] = this.toScreen(d.from[0], d.from[1]);
      const [tx, ty] = this.toScreen(d.at[0], d.at[1]);
      snapLine(ctx, ox, oy, tx, ty, 1.5);
    }
    for (const note of this.notes) {
      const [sx, sy] = this.toScreen(note.x, note.y);
      cross(ctx, sx, sy, colours.refusal);
      if (note.nearest) {
        const [nx, ny] = this.toScreen(note.nearest[0], note.nearest[1]);
        snapLine(ctx, sx, sy, nx, ny, 1.5);
        ctx.beginPath();
        ctx.arc(nx, ny, TASK_R + 2, 0, 2 * Math.PI);
        ctx.stroke();
        label(ctx, "nearest free", nx + TASK_R + 4, ny, colours.snap, TASK_FONT, this.dpr);
      }
    }
  }

  // -- refusals pinned to a place on the map ------------------------------------------------
  // `marksOnly`: the message is shown next to the point already (the add form open there), so
  // only the point and the nearest free point are drawn, not a second copy of the message.
  addNote(x, y, text, { nearest = null, ttl_ms = 15000, marksOnly = false } = {}) {
    let el = null;
    if (!marksOnly) {
      el = document.createElement("div");
      el.className = "mapnote";
      el.setAttribute("role", "alert");
      el.textContent = text;
      this.canvas.parentElement.appendChild(el);
    }
    const note = { x, y, text, nearest, el };
    this.notes.push(note);
    setTimeout(() => this.removeNote(note), ttl_ms);
    this.requestDraw();
    return note;
  }

  removeNote(note) {
    const i = this.notes.indexOf(note);
    if (i >= 0) this.notes.splice(i, 1);
    note.el?.remove();
    this.requestDraw();
  }

  clearNotes() {
    for (const note of [...this.notes]) this.removeNote(note);
  }

  placeNotes() {
    for (const note of this.notes) {
      if (!note.el) continue;
      const [sx, sy] = this.toScreen(note.x, note.y);
      note.el.style.left = `${Math.round(clamp(sx + 12, 4, this.width - 260))}px`;
      note.el.style.top = `${Math.round(clamp(sy + 10, 4, this.height - 60))}px`;
    }
  }

  // -- what is under the pointer ----------------------------------------------------------
  taskAt(sx, sy) {
    let best = null;
    let bestD = TASK_R + 5;
    for (const t of store.tasks.values()) {
      const [x, y] = this.toScreen(t.location_m[0], t.location_m[1]);
      const d = Math.hypot(x - sx, y - sy);
      // Ties go to the task still to do: a finished one under it never hides it.
      if (d < bestD || (d === bestD && best && STATUS_Z[t.status] > STATUS_Z[best.status])) {
        best = t;
        bestD = d;
      }
    }
    return best;
  }

  agentAt(sx, sy) {
    let best = null;
    let bestD = AGENT_R + 5;
    for (const a of store.agents.values()) {
      const [x, y] = this.toScreen(a.position_m[0], a.position_m[1]);
      const d = Math.hypot(x - sx, y - sy);
      if (d < bestD) {
        best = a;
        bestD = d;
      }
    }
    return best;
  }
}

// Tasks to do are drawn over those done with.
const STATUS_Z = { cancelled: 0, finished: 1, assumed_done: 2, open: 3, queued: 4, executing: 5 };

function clamp(v, lo, hi) {
  return Math.min(hi, Math.max(lo, v));
}

// Labels and task markers are drawn once into small bitmaps, then copied: a thousand tasks a
// frame cost a thousand image copies, not a thousand paths and rasterized strings.
const TASK_FONT = "11px system-ui, sans-serif";
const AGENT_FONT = "bold 11px system-ui, sans-serif";
const sprites = new Map();

function label(ctx, text, x, y, colour, font, dpr) {
  const key = `${font}|${colour}|${dpr}|${text}`;
  let s = sprites.get(key);
  if (!s) {
    const probe = document.createElement("canvas").getContext("2d");
    probe.font = font;
    const w = Math.ceil(probe.measureText(text).width) + 6;
    const h = 16;
    const c = document.createElement("canvas");
    c.width = w * dpr;
    c.height = h * dpr;
    const g = c.getContext("2d");
    g.scale(dpr, dpr);
    g.font = font;
    g.textBaseline = "middle";
    g.lineWidth = 3;
    g.lineJoin = "round";
    g.strokeStyle = "rgba(255, 255, 255, 0.85)";
    g.strokeText(text, 3, h / 2);
    g.fillStyle = colour;
    g.fillText(text, 3, h / 2);
    s = { c, w, h };
    if (sprites.size > 20000) sprites.clear();
    sprites.set(key, s);
  }
  ctx.drawImage(s.c, Math.round(x - 3), Math.round(y - s.h / 2), s.w, s.h);
}

const markers = new Map();

function marker(status, dpr) {
  const key = `${status}|${dpr}`;
  let c = markers.get(key);
  if (!c) {
    const half = TASK_R + 3;
    c = document.createElement("canvas");
    c.width = c.height = 2 * half * dpr;
    const g = c.getContext("2d");
    g.scale(dpr, dpr);
    g.translate(half, half);
    const colour = colours.task[status] ?? "#888";
    g.beginPath();
    if (status === "assumed_done") {
      g.arc(0, 0, TASK_R, 0, 2 * Math.PI);
      g.fillStyle = "rgba(255, 255, 255, 0.8)";
      g.fill();
      g.lineWidth = 2.5;
      g.strokeStyle = colour;
      g.stroke();
    } else {
      // A diamond: tasks never read as agents (darts).
      g.moveTo(0, -TASK_R - 1);
      g.lineTo(TASK_R + 1, 0);
      g.lineTo(0, TASK_R + 1);
      g.lineTo(-TASK_R - 1, 0);
      g.closePath();
      g.globalAlpha = status === "finished" || status === "cancelled" ? 0.75 : 1;
      g.fillStyle = colour;
      g.fill();
      g.globalAlpha = 1;
      g.lineWidth = 1.5;
      g.strokeStyle = "#ffffff";
      g.stroke();
    }
    if (status === "cancelled") {
      g.strokeStyle = "#343a40";
      g.lineWidth = 1.5;
      g.beginPath();
      g.moveTo(-4, -4);
      g.lineTo(4, 4);
      g.moveTo(4, -4);
      g.lineTo(-4, 4);
      g.stroke();
    }
    markers.set(key, c);
  }
  return c;
}

// A dashed line in the snap colour, from a point to where it snaps (a click, a drag, a refusal's
// nearest free point); the colour and width stay set for what is drawn at its end.
function snapLine(ctx, x0, y0, x1, y1, width) {
  ctx.strokeStyle = colours.snap;
  ctx.lineWidth = width;
  ctx.setLineDash([4, 3]);
  ctx.beginPath();
  ctx.moveTo(x0, y0);
  ctx.lineTo(x1, y1);
  ctx.stroke();
  ctx.setLineDash([]);
}

function cross(ctx, x, y, colour) {
  ctx.strokeStyle = colour;
  ctx.lineWidth = 2.5;
  ctx.beginPath();
  ctx.moveTo(x - 6, y - 6);
  ctx.lineTo(x + 6, y + 6);
  ctx.moveTo(x + 6, y - 6);
  ctx.lineTo(x - 6, y + 6);
  ctx.stroke();
}

// The mine as the page reads it (GET /api/map and /api/map/slice): per (x, y) column a code
// (0 free, 1 rock, 2 unknown), the floor under it and the highest free point over it.

import { api } from "./api.js";

export const FREE = 0;
export const ROCK = 1;
export const UNKNOWN = 2;

function flat(rows, Type, missing) {
  const ny = rows.length;
  const nx = ny ? rows[0].length : 0;
  const out = new Type(nx * ny);
  for (let j = 0; j < ny; j++) {
    const row = rows[j];
    for (let i = 0; i < nx; i++) {
      const v = row[i];
      out[j * nx + i] = v === null ? missing : v;
    }
  }
  return out;
}

export class Grid {
  constructor(map) {
    this.res = map.resolution_m;
    this.min = map.bounds_min_m;
    this.max = map.bounds_max_m;
    [this.nx, this.ny, this.nz] = map.shape;
    this.above = {
      code: flat(map.top, Uint8Array, ROCK),
      floor: flat(map.floor_m, Float32Array, NaN),
      ceiling: flat(map.height_m, Float32Array, NaN),
    };
    this.slices = new Map(); // layer -> {code, floor, ceiling, z}
    this.view = this.above;
    this.layer = null;
  }

  // The column holding (x, y), or -1 outside the map.
  index(x, y) {
    const i = Math.floor((x - this.min[0]) / this.res);
    const j = Math.floor((y - this.min[1]) / this.res);
    if (i < 0 || j < 0 || i >= this.nx || j >= this.ny) return -1;
    return j * this.nx + i;
  }

  centre(k) {
    const i = k % this.nx;
    const j = Math.floor(k / this.nx);
    return [this.min[0] + (i + 0.5) * this.res, this.min[1] + (j + 0.5) * this.res];
  }

  column(x, y) {
    const k = this.index(x, y);
    if (k < 0) return { k, code: ROCK, floor: NaN, ceiling: NaN, outside: true };
    const v = this.view;
    return { k, code: v.code[k], floor: v.floor[k], ceiling: v.ceiling[k], outside: false };
  }

  // The free column nearest (x, y) within radius_m in the current view, or null.
  nearestFree(x, y, radius_m) {
    const r = Math.ceil(radius_m / this.res);
    const ci = Math.floor((x - this.min[0]) / this.res);
    const cj = Math.floor((y - this.min[1]) / this.res);
    let best = null;
    let bestD = Infinity;
    for (let j = Math.max(0, cj - r); j <= Math.min(this.ny - 1, cj + r); j++) {
      for (let i = Math.max(0, ci - r); i <= Math.min(this.nx - 1, ci + r); i++) {
        const k = j * this.nx + i;
        if (this.view.code[k] !== FREE) continue;
        const [cx, cy] = this.centre(k);
        const d = Math.hypot(cx - x, cy - y);
        if (d < bestD && d <= radius_m) {
          bestD = d;
          best = { k, x: cx, y: cy, d };
        }
      }
    }
    return best;
  }

  // Heights of the voxel layers' centres, bottom to top.
  layers() {
    const out = [];
    for (let k = 0; k < this.nz; k++) out.push(this.min[2] + (k + 0.5) * this.res);
    return out;
  }

  // The cut at z_m (fetched once per layer); show it with show().
  async slice(z_m) {
    const cut = await api("GET", `/api/map/slice?z_m=${encodeURIComponent(z_m)}`);
    if (!this.slices.has(cut.layer)) {
      this.slices.set(cut.layer, {
        layer: cut.layer,
        z: cut.z_m,
        code: flat(cut.top, Uint8Array, ROCK),
        floor: flat(cut.floor_m, Float32Array, NaN),
        ceiling: flat(cut.ceiling_m, Float32Array, NaN),
      });
    }
    return this.slices.get(cut.layer);
  }

  show(slice) {
    this.view = slice;
    this.layer = slice.layer;
  }

  useAbove() {
    this.view = this.above;
    this.layer = null;
  }
}

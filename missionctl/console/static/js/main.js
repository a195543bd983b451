// The operator console: boots the map and the panels, then follows the mission's live stream.

import { ApiError } from "./api.js";
import { Grid } from "./grid.js";
import { wire } from "./interact.js";
import { MapView } from "./map.js";
import * as panels from "./panels.js";
import { api } from "./api.js";
import * as palette from "./palette.js";
import { connect, loadStatic, on, store } from "./store.js";

const $ = (id) => document.getElementById(id);

function throttle(fn, ms) {
  let timer = null;
  let again = false;
  return () => {
    if (timer) {
      again = true;
      return;
    }
    fn();
    timer = setTimeout(function tick() {
      if (again) {
        again = false;
        fn();
        timer = setTimeout(tick, ms);
      } else timer = null;
    }, ms);
  };
}

async function boot() {
  let loaded;
  for (;;) {
    try {
      loaded = await loadStatic();
      break;
    } catch (e) {
      $("link-status").textContent = e instanceof ApiError ? `cannot load the mission: ${e.message}` : String(e);
      $("link-status").className = "link down";
      await new Promise((r) => setTimeout(r, 2000));
    }
  }
  const canvas = $("map");
  const grid = new Grid(loaded.map);
  const view = new MapView(canvas, grid);
  const actions = wire({ canvas, view, grid });
  panels.wireTaskList();
  panels.renderMission();

  const taskList = throttle(panels.renderTaskList, 1000);
  const events = throttle(() => panels.flushEvents(), 250);
  let reportDirty = true;
  const report = $("report-section");
  async function refreshReport() {
    if (!report.open || !reportDirty) return;
    reportDirty = false;
    try {
      panels.renderReport(await api("GET", "/api/report?events=false"));
    } catch (e) {
      $("report").textContent = `report: ${e.message}`;
    }
  }
  report.addEventListener("toggle", refreshReport);
  setInterval(refreshReport, 2000);

  on("state", ({ tasksChanged }) => {
    view.requestDraw();
    panels.renderMission();
    panels.renderFleet();
    panels.renderAgent();
    if (tasksChanged) {
      taskList();
      panels.renderTask();
    }
  });
  on("trails", () => view.requestDraw());
  on("event", (e) => {
    panels.queueEvent(e);
    events();
    reportDirty = true;
  });
  on("selection", () => {
    view.requestDraw();
    panels.renderFleet();
    panels.renderAgent();
    panels.renderTask();
    taskList();
    if (store.selectedTask) $("task-section").open = true;
  });
  on("link", panels.renderLink);
  $("show-bids").addEventListener("change", () => panels.flushEvents(true));
  setInterval(panels.renderLink, 500);

  // A slice for a mine with several levels.
  const mode = $("view-mode");
  const slider = $("slice-z");
  const sliceOut = $("slice-z-out");
  const layers = grid.layers();
  slider.min = layers[0];
  slider.max = layers[layers.length - 1];
  slider.step = grid.res;
  const zs = [...store.tasks.values()].map((t) => t.location_m[2]);
  slider.value = zs.length ? zs[Math.floor(zs.length / 2)] : (layers[0] + layers[layers.length - 1]) / 2;
  sliceOut.textContent = Number(slider.value).toFixed(2);
  slider.parentElement.hidden = true;
  let asked = 0;
  async function applyView() {
    slider.parentElement.hidden = mode.value !== "slice";
    const mine = ++asked; // answers may come back out of order: the last asked wins
    try {
      if (mode.value === "slice") {
        const slice = await grid.slice(Number(slider.value));
        if (mine !== asked) return;
        grid.show(slice);
      } else grid.useAbove();
      view.renderBase();
    } catch (e) {
      $("mission-error").textContent = `slice: ${e.message}`;
    }
  }
  mode.addEventListener("change", applyView);
  slider.addEventListener("input", () => {
    sliceOut.textContent = Number(slider.value).toFixed(2);
  });
  slider.addEventListener("change", applyView);

  connect();

  // For the browser tests and anyone curious in the devtools console.
  window.missionctlConsole = {
    store,
    view,
    grid,
    actions,
    palette,
    toPage(x, y) {
      const [sx, sy] = view.toScreen(x, y);
      const r = canvas.getBoundingClientRect();
      return [r.left + sx, r.top + sy];
    },
    stats() {
      return { draw_ms: view.drawMs.slice(), gaps_ms: view.frameGaps.slice(), ingest_ms: store.ingestMs.slice(), frames: store.frames };
    },
  };
  document.body.dataset.ready = "true";
}

boot();

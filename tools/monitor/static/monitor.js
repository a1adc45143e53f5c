// iauv monitor: draws the tree from /api/tree and applies frames (live: /events; replay: /api/state?t=).
"use strict";

const $ = (id) => document.getElementById(id);
const state = { tree: null, rows: [], items: [], trail: [], frame: null, playing: false, request: 0 };

function text(tag, cls, content) {
  const el = document.createElement(tag);
  if (cls) el.className = cls;
  if (content !== undefined) el.textContent = content;
  return el;
}

function valueText(v) {
  if (typeof v === "number") return String(Math.round(v * 1e6) / 1e6);
  if (typeof v === "string") return v;
  return JSON.stringify(v);
}

function buildTree(nodes) {
  const root = $("tree");
  root.textContent = "";
  const lists = {};
  nodes.forEach((n) => {
    const li = text("li");
    li.dataset.index = n.index;
    const row = text("div", "node");
    row.dataset.index = n.index;
    row.dataset.status = "INVALID";
    row.title = n.path || n.name;
    const hasKids = nodes.some((m) => m.parent === n.index);
    const toggle = text("span", "toggle", hasKids ? "\u25be" : "");
    if (hasKids) toggle.addEventListener("click", () => li.classList.toggle("folded"));
    row.append(toggle);
    if (n.role) row.append(text("span", "role", n.role + ":"));
    row.append(text("span", "name", n.name));
    if (n.kind && n.kind !== n.name) row.append(text("span", "kind", n.kind));
    if (n.phase) row.append(text("span", "phase", "phase " + n.phase));
    if (n.on_failure && n.on_failure.length && n.kind !== "on_failure")
      row.append(text("span", "cond", "on " + n.on_failure.join(" | ")));
    if (n.condition) row.append(text("span", "cond", n.condition + (n.reason ? " else " + n.reason : "")));
    const params = Object.entries(n.params || {}).map(([k, v]) => k + "=" + valueText(v)).join(" ");
    if (params) row.append(text("span", "params", params));
    row.append(text("span", "why", ""));
    row.append(text("i", "pill st-INVALID", "INVALID"));
    li.append(row);
    if (hasKids) {
      const ul = text("ul");
      li.append(ul);
      lists[n.index] = ul;
    }
    (n.parent === null ? root : lists[n.parent]).append(li);
    state.rows[n.index] = row;
    state.items[n.index] = li;
  });
}

function applyFrame(frame) {
  if (!frame || !state.tree) return;
  state.frame = frame;
  $("t").textContent = frame.t_s === null || frame.t_s === undefined ? "-" : frame.t_s.toFixed(2);
  $("tick").textContent = frame.tick === null || frame.tick === undefined ? "-" : frame.tick;
  $("phase").textContent = frame.phase || "-";
  const rootStatus = frame.ended || frame.status[0] || "-";
  const pill = $("root-status");
  pill.textContent = rootStatus;
  pill.className = "pill st-" + rootStatus;
  pill.dataset.status = rootStatus;
  document.body.dataset.ended = frame.ended || "";
  document.body.dataset.paused = frame.paused ? "true" : "false";
  if (state.tree.mode === "live" && !frame.ended) {
    $("link").textContent = frame.paused ? "paused" : "connected";
    const pace = frame.speed === null || frame.speed === undefined ? "max" : String(frame.speed);
    if (document.activeElement !== $("pace") && [...$("pace").options].some((o) => o.value === pace))
      $("pace").value = pace;
  }
  const active = new Set(frame.active || []);
  const why = {};
  (frame.failures || []).forEach((f) => {
    if (f.index !== null && f.index !== undefined) why[f.index] = f.reason + ": " + f.message;
  });
  frame.status.forEach((s, i) => {
    const row = state.rows[i];
    if (!row) return;
    if (row.dataset.status !== s) {
      row.dataset.status = s;
      const p = row.lastChild;
      p.textContent = s;
      p.className = "pill st-" + s;
    }
    const on = active.has(i);
    if (row.classList.contains("active") !== on) row.classList.toggle("active", on);
    const w = row.children[row.children.length - 2];
    const reason = why[i] && (s === "FAILURE" || s === "HALTED") ? why[i] : "";
    if (w.textContent !== reason) w.textContent = reason;
  });
  const failuresKey = JSON.stringify(frame.failures || []);
  if (failuresKey !== state.failuresKey) {        // redrawn only when they change
    state.failuresKey = failuresKey;
    const fl = $("failures");
    fl.textContent = "";
    (frame.failures || []).forEach((f) => {
      const at = typeof f.t_s === "number" ? f.t_s.toFixed(1) + " s " : "";
      fl.append(text("li", "", at + f.reason + " at " + f.node + ": " + f.message));
    });
  }
  const boardKey = JSON.stringify(frame.blackboard || {});
  if (boardKey !== state.boardKey) {
    state.boardKey = boardKey;
    const body = $("blackboard").tBodies[0];
    body.textContent = "";
    Object.keys(frame.blackboard || {}).sort().forEach((k) => {
      const tr = text("tr");
      tr.append(text("td", "", k), text("td", "", valueText(frame.blackboard[k])));
      body.append(tr);
    });
  }
  drawView(frame.view || {});
}

function foldIdle() {
  const f = state.frame;
  state.items.forEach((li, i) => {
    if (!li || !li.querySelector("ul")) return;
    const s = f ? f.status[i] : "INVALID";
    li.classList.toggle("folded", s !== "RUNNING" && i !== 0);
  });
}

// -- top view: north up, east right, equal scale ----------------------------------------------------
function drawView(view) {
  const canvas = $("view");
  const g = canvas.getContext("2d");
  g.clearRect(0, 0, canvas.width, canvas.height);
  const est = view.estimate, pan = view.panel, tru = view.truth || {};
  if (est) {
    const last = state.trail[state.trail.length - 1];
    if (!last || Math.hypot(last.x_m - est.x_m, last.y_m - est.y_m) > 0.02) state.trail.push(est);
    if (state.trail.length > 2000) state.trail.shift();
  }
  const pts = [...state.trail, pan, tru.vehicle, tru.panel].filter(Boolean);
  if (!pts.length) {
    g.fillStyle = "#777";
    g.fillText("no navigation yet", 10, 20);
    return;
  }
  let xs = pts.map((p) => p.x_m), ys = pts.map((p) => p.y_m);
  let cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = (Math.min(...ys) + Math.max(...ys)) / 2;
  const span = Math.max(4, Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys)) * 1.25;
  const scale = Math.min(canvas.width, canvas.height) / span;
  const px = (p) => [canvas.width / 2 + (p.y_m - cy) * scale, canvas.height / 2 - (p.x_m - cx) * scale];
  // grid, 1 m
  g.strokeStyle = "#eee";
  g.lineWidth = 1;
  for (let k = Math.floor(cx - span); k <= cx + span; k++) {
    const [, y] = px({ x_m: k, y_m: cy });
    g.beginPath(); g.moveTo(0, y); g.lineTo(canvas.width, y); g.stroke();
  }
  for (let k = Math.floor(cy - span); k <= cy + span; k++) {
    const [x] = px({ x_m: cx, y_m: k });
    g.beginPath(); g.moveTo(x, 0); g.lineTo(x, canvas.height); g.stroke();
  }
  g.strokeStyle = "#90caf9";
  g.beginPath();
  state.trail.forEach((p, i) => { const [x, y] = px(p); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
  g.stroke();
  const glyph = (p, colour, fill, kind) => {
    const [x, y] = px(p);
    g.save();
    g.translate(x, y);
    g.rotate(p.yaw_rad);           // yaw from north towards east = clockwise on a north-up screen
    g.beginPath();
    if (kind === "vehicle") { g.moveTo(0, -11); g.lineTo(7, 8); g.lineTo(-7, 8); g.closePath(); }
    else { g.rect(-9, -4, 18, 8); g.moveTo(0, -4); g.lineTo(0, -14); }
    g.lineWidth = 2;
    g.strokeStyle = colour;
    if (fill) { g.fillStyle = colour; g.fill(); }
    g.stroke();
    g.restore();
  };
  if (tru.panel) glyph(tru.panel, "#555", false, "panel");
  if (tru.vehicle) glyph(tru.vehicle, "#555", false, "vehicle");
  if (pan) glyph(pan, "#fb8c00", true, "panel");
  if (est) glyph(est, "#1e88e5", true, "vehicle");
  g.fillStyle = "#333";
  g.fillText("N \u2191   1 m grid", 8, 14);
}

// -- live -------------------------------------------------------------------------------------------
async function control(action, value) {
  const r = await fetch("/api/control", { method: "POST", headers: { "Content-Type": "application/json" },
                                          body: JSON.stringify({ action, value }) });
  return r.json();
}

function startLive() {
  if (state.tree.controls) {
    $("live-controls").hidden = false;
    $("pause").addEventListener("click", () => control("pause"));
    $("resume").addEventListener("click", () => control("resume"));
    $("step").addEventListener("click", () => control("step"));
    $("pace").addEventListener("change", () => {
      const v = $("pace").value;
      control("speed", v === "max" ? null : parseFloat(v));
    });
  }
  fetch("/api/state").then((r) => r.json()).then(applyFrame);
  const source = new EventSource("/events");
  $("link").textContent = "connected";
  source.onmessage = (ev) => applyFrame(JSON.parse(ev.data));
  source.addEventListener("end", () => {
    source.close();
    $("link").textContent = "run ended";
    document.body.dataset.stream = "ended";
  });
  source.onerror = () => {
    if (document.body.dataset.stream !== "ended") $("link").textContent = "disconnected";
  };
}

// -- replay -----------------------------------------------------------------------------------------
async function showAt(t) {
  const id = ++state.request;
  const r = await fetch("/api/state?t=" + encodeURIComponent(t));
  const frame = await r.json();
  if (id !== state.request) return;        // a newer position was asked meanwhile
  if (frame.t_s < (state.frame ? state.frame.t_s : -1)) state.trail = [];
  applyFrame(frame);
  $("slider-label").textContent = t.toFixed(2) + " / " + state.tree.end_s.toFixed(2) + " s";
  document.body.dataset.shownT = String(t);
}

function startReplay() {
  const tree = state.tree;
  $("replay-controls").hidden = false;
  const slider = $("slider");
  slider.min = tree.start_s;
  slider.max = tree.end_s;
  slider.step = "any";
  slider.value = tree.start_s;
  slider.addEventListener("input", () => { state.trail = []; showAt(parseFloat(slider.value)); });
  let last = null;
  const frameLoop = (now) => {
    if (!state.playing) return;
    if (last !== null) {
      const t = Math.min(tree.end_s, parseFloat(slider.value) + (now - last) / 1000 * parseFloat($("speed").value));
      slider.value = t;
      showAt(t);
      if (t >= tree.end_s) { state.playing = false; $("play").textContent = "Play"; }
    }
    last = now;
    if (state.playing) requestAnimationFrame(frameLoop);
  };
  $("play").addEventListener("click", () => {
    state.playing = !state.playing;
    $("play").textContent = state.playing ? "Pause" : "Play";
    if (state.playing) {
      if (parseFloat(slider.value) >= tree.end_s) { slider.value = tree.start_s; state.trail = []; }
      last = null;
      requestAnimationFrame(frameLoop);
    }
  });
  showAt(tree.start_s);
}

// For scripts and tests: show the replay at mission time t (what moving the slider there does).
window.iauvShowAt = (t) => { $("slider").value = t; state.trail = []; return showAt(t); };

async function main() {
  state.tree = await (await fetch("/api/tree")).json();
  $("mission").textContent = state.tree.mission;
  $("mode").textContent = state.tree.mode === "live" ? "live run" :
    "replay" + (state.tree.seed !== null && state.tree.seed !== undefined ? ", seed " + state.tree.seed : "") +
    (state.tree.scenario ? ", scenario " + state.tree.scenario : "");
  document.title = "iauv monitor: " + state.tree.mission;
  buildTree(state.tree.nodes);
  $("expand-all").addEventListener("click", () => state.items.forEach((li) => li && li.classList.remove("folded")));
  $("collapse-idle").addEventListener("click", foldIdle);
  if (state.tree.mode === "live") startLive(); else startReplay();
  document.body.dataset.ready = "true";
}

main();

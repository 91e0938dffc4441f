// USV operator station page: the lake in the map frame (x east, y north, metres), drawn as SVG
// from the mission file; every asset comes from the station itself (no internet at the lake).
"use strict";

const NS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);
const S = {
  mission: null, // the station's mission view
  features: [], // editable copy: {index, role, name, rings, editable}
  dirty: false,
  plan: null,
  selected: -1,
  drawing: null, // {role, points: [[x, y], ...]}
  drag: null, // {feature, vertex}
  fault: null, // {feature, text}
  track: [],
  swept: [],
  state: null,
  eventSeq: 0,
  view: null, // {x0, y0, w, h} of the viewBox (svg units: x, -y)
  config: { tile_url: "" },
  stream: null,
};

// ------------------------------------------------------------------ helpers
function el(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
const P = (p) => `${p[0].toFixed(3)},${(-p[1]).toFixed(3)}`;
function ringPath(rings) {
  return rings.filter((r) => r.length).map((r) => "M" + r.map(P).join("L") + "Z").join(" ");
}
function clear(id) { const g = $(id); while (g.firstChild) g.removeChild(g.firstChild); return g; }
function token() { return $("token").value.trim(); }
function pxToMap(px) { // metres per screen pixel, times px
  const svg = $("map");
  return S.view ? (px * S.view.w) / Math.max(svg.clientWidth, 1) : px;
}
function centroid(ring) {
  let x = 0, y = 0;
  const n = Math.max(ring.length - 1, 1);
  for (let i = 0; i < n; i++) { x += ring[i][0]; y += ring[i][1]; }
  return [x / n, y / n];
}
function fmt(v, digits, unit) {
  return v === null || v === undefined || Number.isNaN(v) ? "-" : `${Number(v).toFixed(digits)}${unit || ""}`;
}

async function api(method, path, body) {
  const opts = { method, headers: {} };
  if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  if (token()) opts.headers.Authorization = "Bearer " + token();
  const r = await fetch(path, opts);
  let data;
  try { data = await r.json(); } catch (e) { data = { error: `HTTP ${r.status}` }; }
  if (!r.ok) {
    const err = new Error(data.error || `HTTP ${r.status}`);
    err.status = r.status;
    err.feature = data.feature;
    throw err;
  }
  return data;
}

function logLine(level, text) {
  const li = document.createElement("li");
  li.className = level;
  li.textContent = `${new Date().toLocaleTimeString()} ${text}`;
  const list = $("events");
  list.insertBefore(li, list.firstChild);
  while (list.children.length > 400) list.removeChild(list.lastChild);
}
function showFault(text, feature) {
  S.fault = text ? { text, feature: feature === undefined ? null : feature } : null;
  const box = $("fault");
  box.hidden = !text;
  box.textContent = text || "";
  renderFeatures();
}

// ------------------------------------------------------------------ drawing
function setView() {
  const shore = S.features.find((f) => f.role === "shoreline");
  const pts = shore ? shore.rings[0] : S.features.flatMap((f) => f.rings.flat());
  if (!pts.length) return;
  const xs = pts.map((p) => p[0]), ys = pts.map((p) => -p[1]);
  const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const m = 0.05 * Math.max(x1 - x0, y1 - y0, 1);
  S.view = { x0: x0 - m, y0: y0 - m, w: x1 - x0 + 2 * m, h: y1 - y0 + 2 * m };
  $("map").setAttribute("viewBox", `${S.view.x0} ${S.view.y0} ${S.view.w} ${S.view.h}`);
  $("map").setAttribute("preserveAspectRatio", "xMidYMid meet");
}

function renderLake() {
  const g = clear("layer-lake");
  for (const f of S.features.filter((f) => f.role === "shoreline")) {
    el("path", { d: ringPath(f.rings), class: "water", "fill-rule": "evenodd", "vector-effect": "non-scaling-stroke" }, g);
  }
  if (S.mission) {
    const h = S.mission.home;
    const r = pxToMap(5);
    el("rect", { x: h[0] - r, y: -h[1] - r, width: 2 * r, height: 2 * r, class: "home" }, g);
  }
  renderTiles();
}

function renderFeatures() {
  const g = clear("layer-features");
  const labels = clear("layer-labels");
  const edit = clear("layer-edit");
  const font = pxToMap(12);
  S.features.forEach((f, i) => {
    if (!f.editable) return;
    let cls = f.role;
    if (i === S.selected) cls += " selected";
    if (S.fault && S.fault.feature === i) cls += " faulty";
    const path = el("path", { d: ringPath(f.rings), class: cls, "fill-rule": "evenodd", "vector-effect": "non-scaling-stroke", "data-index": i }, g);
    path.addEventListener("pointerdown", (ev) => {
      if (S.drawing) return;
      ev.stopPropagation();
      select(i);
    });
    const c = centroid(f.rings[0]);
    const name = el("text", { x: c[0], y: -c[1], class: "name", "font-size": font, "stroke-width": 0.2 * font, "text-anchor": "middle" }, labels);
    name.textContent = f.name || f.role;
  });
  if (S.fault && S.fault.feature !== null && S.features[S.fault.feature]) {
    const f = S.features[S.fault.feature];
    const c = centroid(f.rings[0]);
    const t = el("text", { x: c[0], y: -c[1] + 1.4 * font, class: "label", "font-size": font, "stroke-width": 0.25 * font, "text-anchor": "middle", id: "fault-label" }, labels);
    t.textContent = S.fault.text.replace(/^.*?: feature \d+ \([^)]*\): /, "");
  }
  const sel = S.features[S.selected];
  if (sel && sel.editable && !S.drawing) {
    const ring = sel.rings[0];
    const r = pxToMap(6);
    for (let k = 0; k < ring.length - 1; k++) {
      const h = el("circle", { cx: ring[k][0], cy: -ring[k][1], r, class: "handle", "data-vertex": k }, edit);
      h.addEventListener("pointerdown", (ev) => {
        ev.stopPropagation();
        S.drag = { feature: S.selected, vertex: k };
        $("map").setPointerCapture(ev.pointerId);
      });
    }
  }
  if (S.drawing && S.drawing.points.length) {
    const pts = S.drawing.points;
    el("path", { d: "M" + pts.map(P).join("L"), class: "draft", "vector-effect": "non-scaling-stroke" }, edit);
    const r = pxToMap(5);
    pts.forEach((p) => el("circle", { cx: p[0], cy: -p[1], r, class: "handle" }, edit));
  }
  $("delete").disabled = !(sel && sel.editable);
}

function renderPlan() {
  const g = clear("layer-plan");
  const p = S.plan;
  const table = $("plan-figures");
  table.textContent = "";
  if (!p) { table.insertRow().insertCell().textContent = "no plan yet"; return; }
  for (const c of p.cells) el("path", { d: ringPath([c.polygon]), class: "cell", "vector-effect": "non-scaling-stroke" }, g);
  for (const s of p.segments) {
    const pts = p.path.slice(s.start, s.end + 1);
    if (pts.length > 1) el("path", { d: "M" + pts.map(P).join("L"), class: s.kind, "vector-effect": "non-scaling-stroke" }, g);
  }
  for (const [k, v] of Object.entries(p.stats)) {
    if (typeof v === "object" && v !== null && !Array.isArray(v)) continue;
    const row = table.insertRow();
    row.insertCell().textContent = k;
    row.insertCell().textContent = typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toFixed(3)) : Array.isArray(v) ? v.join(", ") || "none" : String(v);
  }
}

function renderTrack() {
  const g = clear("layer-track");
  if (S.track.length > 1) el("path", { d: "M" + S.track.map(P).join("L"), class: "track", "vector-effect": "non-scaling-stroke" }, g);
}
function renderSwept() {
  const g = clear("layer-swept");
  for (const poly of S.swept) el("path", { d: ringPath(poly), class: "swept", "fill-rule": "evenodd" }, g);
}
function renderBoat(pose) {
  const g = clear("layer-boat");
  if (!pose) return;
  const L = Math.max(0.8, pxToMap(16));
  const c = Math.cos(pose.yaw), s = Math.sin(pose.yaw);
  const pt = (a, b) => [pose.x + a * c - b * s, pose.y + a * s + b * c];
  const tri = [pt(L, 0), pt(-0.6 * L, 0.5 * L), pt(-0.3 * L, 0), pt(-0.6 * L, -0.5 * L)];
  el("path", { d: "M" + tri.map(P).join("L") + "Z", class: "boat", id: "boat", "vector-effect": "non-scaling-stroke" }, g);
}

// Optional background tiles ({z}/{x}/{y} template), placed with an equirectangular
// approximation about the datum (good to ~0.1 m at 1.5 km; the lake outline is the truth).
function renderTiles() {
  const g = clear("layer-tiles");
  const url = S.config.tile_url;
  if (!url || !S.mission || !S.view) return;
  const R = 6378137.0, lat0 = S.mission.datum.lat, lon0 = S.mission.datum.lon;
  const toLatLon = (x, y) => [lat0 + (y / R) * 180 / Math.PI, lon0 + (x / (R * Math.cos(lat0 * Math.PI / 180))) * 180 / Math.PI];
  const toMap = (lat, lon) => [((lon - lon0) * Math.PI / 180) * R * Math.cos(lat0 * Math.PI / 180), ((lat - lat0) * Math.PI / 180) * R];
  const v = S.view;
  const [latN, lonW] = toLatLon(v.x0, -v.y0), [latS, lonE] = toLatLon(v.x0 + v.w, -(v.y0 + v.h));
  const tx = (lon, z) => Math.floor(((lon + 180) / 360) * 2 ** z);
  const ty = (lat, z) => { const r = lat * Math.PI / 180; return Math.floor(((1 - Math.log(Math.tan(r) + 1 / Math.cos(r)) / Math.PI) / 2) * 2 ** z); };
  const lonOf = (x, z) => (x / 2 ** z) * 360 - 180;
  const latOf = (y, z) => { const n = Math.PI - (2 * Math.PI * y) / 2 ** z; return (180 / Math.PI) * Math.atan(Math.sinh(n)); };
  let z = 19;
  while (z > 1 && (tx(lonE, z) - tx(lonW, z) + 1) * (ty(latS, z) - ty(latN, z) + 1) > 36) z--;
  for (let x = tx(lonW, z); x <= tx(lonE, z); x++) {
    for (let y = ty(latN, z); y <= ty(latS, z); y++) {
      const nw = toMap(latOf(y, z), lonOf(x, z)), se = toMap(latOf(y + 1, z), lonOf(x + 1, z));
      el("image", { href: url.replace("{z}", z).replace("{x}", x).replace("{y}", y), x: nw[0], y: -nw[1], width: se[0] - nw[0], height: nw[1] - se[1], preserveAspectRatio: "none" }, g);
    }
  }
}

function renderAll() { setView(); renderLake(); renderPlan(); renderSwept(); renderFeatures(); renderTrack(); renderBoat(S.state && S.state.pose); }

// ------------------------------------------------------------------ live state
function renderState(st) {
  S.state = st;
  const mode = $("mode");
  mode.textContent = st.mode;
  mode.className = `mode mode-${st.mode}`;
  $("mission-name").textContent = st.mission || "no mission";
  $("v-progress").textContent = fmt(100 * st.progress, 1, " %");
  $("v-swept").textContent = fmt(100 * st.swept_fraction, 1, " %");
  $("v-cte").textContent = fmt(st.cross_track_m, 2, " m");
  $("v-speed").textContent = fmt(st.speed, 2, " m/s");
  $("v-pose").textContent = st.pose ? `${st.pose.x.toFixed(1)}, ${st.pose.y.toFixed(1)} m, ${(st.pose.yaw * 180 / Math.PI).toFixed(0)} deg` : "-";
  $("v-latlon").textContent = st.lat === null ? "-" : `${st.lat.toFixed(7)}, ${st.lon.toFixed(7)}`;
  const b = st.battery;
  $("v-battery").textContent = b ? `${fmt(b.voltage, 2, " V")} ${b.percentage === null ? "" : fmt(100 * b.percentage, 0, " %")}` : "not published";
  $("v-follower").textContent = st.follower || "-";
  const health = $("health");
  health.textContent = "";
  const names = Object.keys(st.health);
  if (!names.length) health.insertRow().insertCell().textContent = "no /diagnostics yet";
  for (const name of names) {
    const h = st.health[name];
    const row = health.insertRow();
    row.insertCell().textContent = name;
    const lvl = row.insertCell();
    lvl.textContent = h.level;
    lvl.className = `lvl-${h.level}`;
    row.insertCell().textContent = h.message;
  }
  const m = st.mode;
  const can = { start: ["planned", "stopped", "done"], pause: ["running", "returning"], resume: ["paused", "stopped"], return_home: ["running", "paused", "stopped", "done", "planned"], stop: MODES };
  for (const [cmd, modes] of Object.entries(can)) $(`cmd-${cmd}`).disabled = !modes.includes(m);
  renderBoat(st.pose);
}
const MODES = ["idle", "planned", "running", "paused", "returning", "stopped", "done"];

function onUpdate(msg) {
  if (msg.track_start === 0 && S.track.length) S.track = [];
  if (msg.track.length) { S.track = S.track.concat(msg.track); renderTrack(); }
  if (msg.swept) { S.swept = msg.swept; renderSwept(); }
  for (const e of msg.events) {
    if (e.seq <= S.eventSeq) continue;
    S.eventSeq = e.seq;
    logLine(e.level, e.text);
  }
  renderState(msg.state);
  if (msg.state.planned && !S.plan && !S.planLoading) loadPlan();
}

function connect() {
  if (S.stream) S.stream.close();
  const q = token() ? `?token=${encodeURIComponent(token())}` : "";
  const es = new EventSource(`/api/stream${q}`);
  S.stream = es;
  es.addEventListener("update", (ev) => onUpdate(JSON.parse(ev.data)));
  es.onopen = () => { $("link").textContent = "live"; $("link").classList.remove("down"); };
  es.onerror = () => { $("link").textContent = "link lost: reconnecting"; $("link").classList.add("down"); };
}

// ------------------------------------------------------------------ mission editing
function setMission(view) {
  S.mission = view;
  S.features = view ? view.features.map((f) => ({ ...f, rings: f.rings.map((r) => r.map((p) => [...p])) })) : [];
  S.selected = -1;
  S.dirty = false;
  S.plan = null;
  renderAll();
}
function select(i) {
  S.selected = i;
  renderFeatures();
}
function mapPoint(ev) {
  const svg = $("map");
  const pt = svg.createSVGPoint();
  pt.x = ev.clientX;
  pt.y = ev.clientY;
  const p = pt.matrixTransform(svg.getScreenCTM().inverse());
  return [p.x, -p.y];
}
function startDrawing(role) {
  if (!S.mission) { showFault("load a mission first"); return; }
  S.drawing = { role, points: [] };
  S.selected = -1;
  $("draw-target").classList.toggle("active", role === "target");
  $("draw-dead").classList.toggle("active", role === "dead_zone");
  $("finish").disabled = false;
  renderFeatures();
}
function finishDrawing() {
  const d = S.drawing;
  S.drawing = null;
  $("draw-target").classList.remove("active");
  $("draw-dead").classList.remove("active");
  $("finish").disabled = true;
  if (d && d.points.length >= 3) {
    const n = S.features.filter((f) => f.role === d.role).length + 1;
    const name = `${d.role === "target" ? "target" : "dead zone"} ${n}`;
    S.features.push({ index: null, role: d.role, name, rings: [[...d.points, d.points[0]]], editable: true });
    S.selected = S.features.length - 1;
    S.dirty = true;
    logLine("INFO", `drew ${name} (${d.points.length} vertices): save to keep it`);
  }
  renderFeatures();
}
function deleteSelected() {
  const f = S.features[S.selected];
  if (!f || !f.editable) return;
  S.features.splice(S.selected, 1);
  S.selected = -1;
  S.dirty = true;
  logLine("INFO", `deleted ${f.name || f.role}: save to keep the change`);
  showFault(null);
}

async function saveMission() {
  if (!S.mission) { showFault("load a mission first"); return false; }
  const features = S.features.map((f) => ({ index: f.index, role: f.role, name: f.name, rings: f.rings }));
  try {
    const view = await api("POST", "/api/mission", { features });
    setMission(view);
    showFault(null);
    return true;
  } catch (err) {
    showFault(err.message, err.feature);
    logLine("ERROR", `save: ${err.message}`);
    return false;
  }
}
async function loadPlan() {
  S.planLoading = true;
  try { S.plan = await api("GET", "/api/plan"); } catch (err) { S.plan = null; }
  S.planLoading = false;
  renderPlan();
}
async function requestPlan() {
  if (S.dirty || (S.mission && !S.mission.saved)) { if (!(await saveMission())) return; }
  $("plan").disabled = true;
  logLine("INFO", "planning...");
  try {
    S.plan = await api("POST", "/api/plan", {});
    showFault(null);
    renderPlan();
  } catch (err) {
    showFault(err.message, err.feature);
    logLine("ERROR", `plan: ${err.message}`);
  } finally {
    $("plan").disabled = false;
  }
}
async function sendCommand(command) {
  try {
    const r = await api("POST", "/api/command", { command });
    renderState(r.state);
    showFault(null);
  } catch (err) {
    showFault(`${command}: ${err.message}`);
    logLine("ERROR", `${command}: ${err.message}`);
  }
}
async function loadFile(file) {
  let doc;
  try { doc = JSON.parse(await file.text()); } catch (err) { showFault(`${file.name}: not valid JSON: ${err.message}`); return; }
  try {
    setMission(await api("POST", "/api/mission/load", { geojson: doc, name: file.name }));
    showFault(null);
  } catch (err) {
    showFault(err.message, null);
    logLine("ERROR", `load: ${err.message}`);
  }
}

// ------------------------------------------------------------------ wiring
function wire() {
  const svg = $("map");
  svg.addEventListener("pointerdown", (ev) => {
    if (S.drawing) {
      const p = mapPoint(ev);
      const pts = S.drawing.points;
      if (pts.length >= 3 && Math.hypot(p[0] - pts[0][0], p[1] - pts[0][1]) < pxToMap(10)) { finishDrawing(); return; }
      pts.push([Math.round(p[0] * 1000) / 1000, Math.round(p[1] * 1000) / 1000]);
      renderFeatures();
    } else if (S.selected >= 0) {
      select(-1);
    }
  });
  svg.addEventListener("pointermove", (ev) => {
    if (!S.drag) return;
    const f = S.features[S.drag.feature];
    const ring = f.rings[0];
    const p = mapPoint(ev).map((v) => Math.round(v * 1000) / 1000);
    ring[S.drag.vertex] = p;
    if (S.drag.vertex === 0) ring[ring.length - 1] = [...p];
    S.dirty = true;
    renderFeatures();
  });
  const endDrag = () => { if (S.drag) { S.drag = null; renderFeatures(); } };
  svg.addEventListener("pointerup", endDrag);
  svg.addEventListener("pointercancel", endDrag);
  window.addEventListener("resize", () => { renderFeatures(); renderBoat(S.state && S.state.pose); });
  document.addEventListener("keydown", (ev) => {
    if (ev.target.tagName === "INPUT") return;
    if (ev.key === "Delete" || ev.key === "Backspace") deleteSelected();
    if (ev.key === "Escape") { S.drawing = null; finishDrawing(); }
    if (ev.key === "Enter" && S.drawing) finishDrawing();
  });
  $("draw-target").addEventListener("click", () => startDrawing("target"));
  $("draw-dead").addEventListener("click", () => startDrawing("dead_zone"));
  $("finish").addEventListener("click", finishDrawing);
  $("delete").addEventListener("click", deleteSelected);
  $("save").addEventListener("click", saveMission);
  $("plan").addEventListener("click", requestPlan);
  $("file").addEventListener("change", (ev) => { if (ev.target.files[0]) loadFile(ev.target.files[0]); ev.target.value = ""; });
  for (const b of document.querySelectorAll("[data-command]")) b.addEventListener("click", () => sendCommand(b.dataset.command));
  $("token").addEventListener("change", () => { sessionStorage.setItem("usv-token", token()); connect(); });
}

async function init() {
  const params = new URLSearchParams(location.search);
  const t = params.get("token") || sessionStorage.getItem("usv-token") || "";
  $("token").value = t;
  if (params.get("token")) {
    sessionStorage.setItem("usv-token", t);
    history.replaceState(null, "", location.pathname); // keep the token out of the address bar
  }
  wire();
  try { S.config = await api("GET", "/api/config"); } catch (err) { logLine("ERROR", `config: ${err.message}`); }
  try {
    const st = await api("GET", "/api/state");
    if (st.mission) setMission(await api("GET", "/api/mission"));
    if (st.planned) await loadPlan();
    renderState(st);
  } catch (err) {
    logLine("ERROR", err.message);
  }
  connect();
}
document.addEventListener("DOMContentLoaded", init);

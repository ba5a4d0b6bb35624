// groundstation dashboard: plain JS against the REST API (/api/v1) and its SSE events.
"use strict";
// The token, authFetch, api, blobUrl, showLogin and readEvents live in auth.js.
function downloadLink(a, p, name) {
  a.href = "#";
  a.onclick = async (e) => {
    e.preventDefault();
    try { const u = await blobUrl(p, `dl:${name}`); const d = el("a"); d.href = u; d.download = name; d.click(); }
    catch (err) { addEvent(`download of ${name} failed: ${err}`); }
  };
}
function onToken() { loadSessions(); }
let current = null;
let source = null;
// The selected session's occupancy grid (occupancy.json) once its PNG has loaded, and the
// trajectory and tracks last fetched, which are drawn over it.
let grid = null;
let lastTraj = [], lastTracks = [];
// Overlay pixels per grid cell: the grid is small (5 cm cells), the overlay lines stay sharp.
const OVERLAY_SCALE = 4;
// The live backend stores a map version about every keyframe, and an open session's grid is
// rebuilt on each request: refetch it at most this often (ms), the last event always wins.
const MAP_REFRESH_MIN_MS = 5000;
let mapTimer = null, mapFetched = 0;
// Live events (SSE) can be turned off, e.g. on a poor link: ?live=0 or the checkbox.
const liveBox = document.getElementById("live");
liveBox.checked = new URLSearchParams(location.search).get("live") !== "0";
liveBox.onchange = () => { if (current) connectEvents(current); };


async function health() {
  const h = document.getElementById("health");
  try { await fetch("/readyz").then((r) => { if (!r.ok) throw r.status; }); h.textContent = "ready"; h.className = "pill ok"; }
  catch (e) { h.textContent = "not ready"; h.className = "pill bad"; }
}

async function loadSessions() {
  let body;
  try { body = await api("/api/v1/sessions?limit=50"); } catch (e) { return; }
  const list = Array.isArray(body) ? body : (body.sessions || body.items || []);
  const tbody = document.querySelector("#sessions tbody");
  tbody.replaceChildren();
  document.getElementById("sessions-empty").hidden = list.length > 0;
  for (const s of list) {
    const tr = el("tr");
    tr.dataset.id = s.id;
    if (current === s.id) tr.className = "selected";
    for (const v of [s.drone_id, new Date(s.started_at).toLocaleString(), s.status, s.frames_stored, s.frames_rejected, s.frames_dropped]) tr.append(el("td", String(v)));
    tr.onclick = () => select(s.id);
    tbody.append(tr);
  }
  if (!current && list.length) select(list[0].id);
}

async function select(id) {
  current = id;
  document.getElementById("detail").hidden = false;
  document.getElementById("detail-id").textContent = id;
  const base = `/api/v1/sessions/${id}`;
  downloadLink(document.getElementById("csv-link"), `${base}/tracks.csv`, "tracks.csv");
  downloadLink(document.getElementById("tum-link"), `${base}/trajectory?format=tum`, "trajectory.tum");
  downloadLink(document.getElementById("ply-link"), `${base}/map.ply`, "map.ply");
  downloadLink(document.getElementById("occ-link"), `${base}/map/occupancy.png`, "occupancy.png");
  for (const tr of document.querySelectorAll("#sessions tbody tr")) tr.className = tr.dataset.id === id ? "selected" : "";
  grid = null;
  showGrid(false);
  connectEvents(id);
  refreshMap();
  await refreshDetail();
}

// Server-Sent Events over fetch (EventSource cannot send the token header): parses the
// stream's `event:` / `data:` blocks.
function connectEvents(id) {
  if (source) { source.abort(); source = null; }
  if (!liveBox.checked) return;
  const ctl = new AbortController();
  source = ctl;
  const onEvent = (kind, data) => {
    if (kind === "map") { addEvent(`map: ${data}`); scheduleMap(); return; } // a new map version moves keyframes
    addEvent(kind === "message" ? data : `${kind}: ${data}`);
  };
  readEvents(`/api/v1/sessions/${id}/events`, ctl.signal, onEvent)
    .catch(() => { /* aborted or the stream ended */ });
}

function scheduleMap() {
  if (mapTimer) return;
  const wait = Math.max(0, mapFetched + MAP_REFRESH_MIN_MS - Date.now());
  mapTimer = setTimeout(() => { mapTimer = null; refreshMap(); refreshDetail(); }, wait);
}

function showGrid(on) {
  document.getElementById("grid-wrap").hidden = !on;
  document.getElementById("map").hidden = on;
}

// Fetches the grid's place in the world, then its PNG; the overlay is drawn once it loaded.
async function refreshMap() {
  const id = current;
  if (!id) return;
  mapFetched = Date.now();
  const base = `/api/v1/sessions/${id}`;
  let info;
  try { info = await api(`${base}/map/occupancy.json`); } catch (e) { return; /* no SLAM map (yet) */ }
  if (id !== current) return;
  const img = document.getElementById("occupancy");
  img.onload = () => {
    if (id !== current) return;
    grid = info;
    img.dataset.loaded = `${img.naturalWidth}x${img.naturalHeight}`;
    img.dataset.mapVersion = String(info.map_version);
    document.getElementById("map-version").textContent = `· map v${info.map_version}`;
    showGrid(true);
    drawOverlay();
  };
  img.onerror = () => { if (id === current && !grid) showGrid(false); };
  try { img.src = await blobUrl(`${base}/map/occupancy.png?v=${info.map_version}`, "occupancy"); }
  catch (e) { if (id === current && !grid) showGrid(false); }
}

// World point [x, y, z] -> overlay pixel (cell centre), per occupancy.json's frame.
function toGrid(p) {
  const dot = (a) => a[0] * p[0] + a[1] * p[1] + a[2] * p[2];
  return [(Math.floor(dot(grid.x_axis) / grid.cell) - grid.origin[0] + 0.5) * OVERLAY_SCALE,
          (Math.floor(dot(grid.y_axis) / grid.cell) - grid.origin[1] + 0.5) * OVERLAY_SCALE];
}

function drawOverlay() {
  const c = document.getElementById("overlay");
  c.width = grid.width * OVERLAY_SCALE; c.height = grid.height * OVERLAY_SCALE;
  const g = c.getContext("2d");
  const pts = lastTraj.filter((p) => Array.isArray(p.pose) && p.pose.slice(0, 3).every(Number.isFinite)).map((p) => toGrid(p.pose));
  g.strokeStyle = "#1f6feb"; g.lineWidth = 2; g.beginPath();
  pts.forEach((q, i) => (i ? g.lineTo(q[0], q[1]) : g.moveTo(q[0], q[1])));
  g.stroke();
  if (pts.length) { const q = pts[pts.length - 1]; g.fillStyle = "#1f6feb"; g.beginPath(); g.arc(q[0], q[1], 4, 0, 2 * Math.PI); g.fill(); }
  g.fillStyle = "#ff8c1a";
  for (const t of lastTracks) {
    if (!t.last_head_map) continue;
    const q = toGrid(t.last_head_map); g.beginPath(); g.arc(q[0], q[1], 5, 0, 2 * Math.PI); g.fill();
  }
  c.dataset.points = String(pts.length);
}

function addEvent(text) {
  const ol = document.getElementById("events");
  ol.prepend(el("li", text));
  while (ol.children.length > 100) ol.lastChild.remove();
}

async function refreshDetail() {
  if (!current) return;
  const base = `/api/v1/sessions/${current}`;
  try {
    const s = await api(base);
    const counts = document.getElementById("counts");
    counts.replaceChildren();
    for (const k of ["frames_received", "frames_stored", "frames_duplicate", "frames_dropped", "frames_rejected"]) {
      const d = el("div"); d.append(el("b", String(s[k] ?? 0)), el("span", k.replace("frames_", ""))); counts.append(d);
    }
    // What each pipeline did: perception runs after storage and may skip frames.
    for (const [stage, n] of Object.entries(s.frames_processed || {})) {
      const skipped = (s.frames_skipped || {})[stage] || 0;
      const failed = (s.failed_stages || {})[stage];
      const d = el("div");
      d.append(el("b", String(n)), el("span", `${stage}${skipped ? ` (${skipped} skipped)` : ""}${failed ? " FAILED" : ""}`));
      if (failed) d.title = failed.reason;
      counts.append(d);
    }
  } catch (e) { /* session vanished */ }
  let tracks = [];
  try { const t = await api(`${base}/tracks`); tracks = Array.isArray(t) ? t : (t.tracks || []); } catch (e) { /* no tracking stage */ }
  let skeletons = [];
  try { skeletons = (await api(`${base}/skeletons`)).skeletons || []; } catch (e) { /* older server */ }
  const posture = new Map(skeletons.map((s) => [`${s.kind}/${s.track_id}`, s.posture]));
  const tbody = document.querySelector("#tracks tbody");
  tbody.replaceChildren();
  for (const t of tracks) {
    const tr = el("tr");
    const p = posture.get(`${t.kind}/${t.track_id}`);
    for (const v of [t.id ?? t.track_id, t.kind, t.status, t.first_seq, t.last_seq, t.length, p]) tr.append(el("td", String(v ?? "")));
    tbody.append(tr);
  }
  drawSkeletons(skeletons);
  let traj = [];
  let restarts = [];
  try {
    const j = await api(`${base}/trajectory`);
    traj = Array.isArray(j) ? j : (j.poses || []);
    restarts = j.restarts || [];
  } catch (e) { /* no SLAM stage */ }
  // A service restart made SLAM begin a fresh map: say where, the two parts are not aligned.
  const warn = document.getElementById("map-restarts");
  warn.hidden = !restarts.length;
  warn.textContent = restarts.length ? `SLAM restarted with a fresh map after frame ${restarts.map((r) => r.after_seq).join(", ")} (service restart): poses after it are not aligned to those before.` : "";
  lastTraj = traj; lastTracks = tracks;
  if (grid) drawOverlay(); else drawMap(traj, tracks);
  try {
    const k = await api(`${base}/keyframes`);
    const kfs = Array.isArray(k) ? k : (k.keyframes || []);
    if (kfs.length) {
      const last = kfs[kfs.length - 1];
      const img = document.getElementById("frame");
      img.src = await blobUrl(`${base}/keyframes/${last.id ?? last.kf_id}/color.jpg`, "keyframe");
      img.hidden = false;
      document.getElementById("frame-empty").hidden = true;
    }
  } catch (e) { /* no keyframes */ }
}

// OpenPose's limbs between the 18 keypoints, as names.
const LIMBS = [["neck", "right_shoulder"], ["right_shoulder", "right_elbow"], ["right_elbow", "right_wrist"],
  ["neck", "left_shoulder"], ["left_shoulder", "left_elbow"], ["left_elbow", "left_wrist"],
  ["neck", "right_hip"], ["right_hip", "right_knee"], ["right_knee", "right_ankle"],
  ["neck", "left_hip"], ["left_hip", "left_knee"], ["left_knee", "left_ankle"],
  ["neck", "nose"], ["nose", "right_eye"], ["right_eye", "right_ear"], ["nose", "left_eye"], ["left_eye", "left_ear"]];

// Each person's latest skeleton as a stick figure in their box, with the posture it shows.
function drawSkeletons(skeletons) {
  const box = document.getElementById("skeletons");
  box.replaceChildren();
  document.getElementById("skeletons-empty").hidden = skeletons.length > 0;
  for (const s of skeletons) {
    const fig = el("figure");
    fig.className = "skeleton";
    fig.dataset.track = String(s.track_id);
    fig.dataset.posture = s.posture || "unknown";
    fig.dataset.keypoints = String((s.keypoints || []).length);
    const c = document.createElement("canvas");
    c.width = 90; c.height = 150;
    const b = s.bbox || { x: 0, y: 0, w: 1, h: 1 };
    // Box plus a margin, fitted into the tile with its aspect kept.
    const [x0, y0, w, h] = [b.x - 0.2 * b.w, b.y - 0.1 * b.h, 1.4 * b.w, 1.2 * b.h];
    const k = Math.min(c.width / w, c.height / h);
    const at = new Map((s.keypoints || []).map((p) => [p.name, [(p.x - x0) * k, (p.y - y0) * k]]));
    const g = c.getContext("2d");
    g.fillStyle = "#0d1117"; g.fillRect(0, 0, c.width, c.height);
    g.strokeStyle = "#8b98a5"; g.strokeRect((b.x - x0) * k, (b.y - y0) * k, b.w * k, b.h * k);
    g.strokeStyle = "#3fb950"; g.lineWidth = 2;
    for (const [a, z] of LIMBS) {
      if (!at.has(a) || !at.has(z)) continue;
      g.beginPath(); g.moveTo(...at.get(a)); g.lineTo(...at.get(z)); g.stroke();
    }
    g.fillStyle = "#ff8c1a";
    for (const [x, y] of at.values()) { g.beginPath(); g.arc(x, y, 2.5, 0, 2 * Math.PI); g.fill(); }
    fig.append(c, el("figcaption", `#${s.track_id} ${s.posture || "unknown"} · seq ${s.seq}`));
    box.append(fig);
  }
}

function drawMap(traj, tracks) {
  const c = document.getElementById("map");
  const g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  // Top-down: x right, z forward of the map frame (camera convention y down).
  const pts = traj.map((p) => (p.pose ? [p.pose[0], p.pose[2]] : p.position ? [p.position[0], p.position[2]] : [p.tx, p.tz])).filter((p) => p.every(Number.isFinite));
  const people = tracks.flatMap((t) => (t.last_head_map ? [[t.last_head_map[0], t.last_head_map[2]]] : []));
  const all = pts.concat(people);
  if (!all.length) { g.fillStyle = "#8b98a5"; g.fillText("no map yet", 10, 20); return; }
  const xs = all.map((p) => p[0]), zs = all.map((p) => p[1]);
  const [x0, x1, z0, z1] = [Math.min(...xs), Math.max(...xs), Math.min(...zs), Math.max(...zs)];
  const s = Math.min((c.width - 40) / Math.max(x1 - x0, 0.5), (c.height - 40) / Math.max(z1 - z0, 0.5));
  const tx = (x) => 20 + (x - x0) * s, tz = (z) => c.height - 20 - (z - z0) * s;
  g.strokeStyle = "#58a6ff"; g.lineWidth = 2; g.beginPath();
  pts.forEach((p, i) => (i ? g.lineTo(tx(p[0]), tz(p[1])) : g.moveTo(tx(p[0]), tz(p[1]))));
  g.stroke();
  g.fillStyle = "#ff8c1a";
  for (const p of people) { g.beginPath(); g.arc(tx(p[0]), tz(p[1]), 5, 0, 2 * Math.PI); g.fill(); }
}

health();
loadSessions();
setInterval(() => { health(); loadSessions(); refreshDetail(); }, 3000);

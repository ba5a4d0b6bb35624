// groundstation SAR map: every find of the search and every drone's flight path on one map
// (Leaflet, vendored), live from /api/v1/events. Without a tile server (offline in the field)
// it draws on a local metric grid (east / north metres from the first position); with one
// configured (`[http] map_tiles`) on its tiles.
"use strict";
// Metres per degree of latitude (WGS84 mean), for the local grid only (display, not geodesy).
const M_PER_DEG_LAT = 111_132;
// Grid spacing of the local view, metres.
const GRID_M = 10;
// A find newer than this is highlighted (ms).
const NEWEST_MS = 60_000;
const sar = { markers: new Map(), circles: new Map(), finds: new Map(), paths: new Map(), selected: null };
window.sar = sar;
let map, project, origin = null, gridLayer = null;

function localProjection(lat0, lon0) {
  const k = Math.cos((lat0 * Math.PI) / 180) * M_PER_DEG_LAT;
  return (lat, lon) => [(lat - lat0) * M_PER_DEG_LAT, (lon - lon0) * k];
}

function drawGrid() {
  if (!gridLayer) return;
  gridLayer.clearLayers();
  const b = map.getBounds();
  const [s, w, n, e] = [b.getSouth(), b.getWest(), b.getNorth(), b.getEast()];
  const step = GRID_M * Math.max(1, 2 ** Math.floor(Math.log2(Math.max(1, (n - s) / (GRID_M * 20)))));
  for (let x = Math.floor(w / step) * step; x <= e; x += step) L.polyline([[s, x], [n, x]], { color: "#26313b", weight: 1, interactive: false }).addTo(gridLayer);
  for (let y = Math.floor(s / step) * step; y <= n; y += step) L.polyline([[y, w], [y, e]], { color: "#26313b", weight: 1, interactive: false }).addTo(gridLayer);
  document.getElementById("grid-note").textContent = `local grid: ${step} m squares, north up`;
}

async function setup() {
  let cfg = {};
  try { cfg = await fetch("/dashboard/map-config.json").then((r) => r.json()); } catch (e) { /* defaults */ }
  if (cfg.tiles) {
    map = L.map("sar-map", { maxZoom: 22 });
    L.tileLayer(cfg.tiles, { maxZoom: 22, attribution: cfg.attribution || "" }).addTo(map);
    project = (lat, lon) => [lat, lon];
    map.setView([0, 0], 2);
  } else {
    map = L.map("sar-map", { crs: L.CRS.Simple, minZoom: -6, maxZoom: 6, zoomSnap: 0.25 });
    map.setView([0, 0], 0);
    gridLayer = L.layerGroup().addTo(map);
    map.on("moveend zoomend", drawGrid);
  }
}

// The local grid is anchored at the first position the page sees.
function at(lat, lon) {
  if (!project) { origin = [lat, lon]; project = localProjection(lat, lon); }
  return project(lat, lon);
}

function fmt(v, d) { return Number(v).toFixed(d); }

// A tentative find (a glimpse of one drone) is worth a look, not yet a person.
function isTentative(f) { return f.confirmed === false; }

function drawFind(f) {
  const ll = at(f.lat, f.lon);
  sar.finds.set(f.id, f);
  const newest = Date.now() - Date.parse(f.last_seen_at) < NEWEST_MS;
  // Drawn hollow and dashed.
  const tentative = isTentative(f);
  const style = { radius: 8, weight: 2, color: newest ? "#f85149" : "#ff8c1a", fillOpacity: tentative ? 0.1 : 0.9, dashArray: tentative ? "3 3" : null, className: `find-marker${newest ? " newest" : ""}${tentative ? " tentative" : ""}` };
  let m = sar.markers.get(f.id);
  if (m) { m.setLatLng(ll); m.setStyle(style); } else {
    m = L.circleMarker(ll, style).addTo(map);
    m.on("click", () => select(f.id));
    sar.markers.set(f.id, m);
  }
  m.bindTooltip(`Find ${f.id}${tentative ? " (tentative)" : ""}${f.posture ? ` · ${f.posture}` : ""} · ±${fmt(f.sigma_m, 1)} m`);
  // The 1-sigma uncertainty: map units are metres on the grid and on tiles alike.
  let c = sar.circles.get(f.id);
  if (c) { c.setLatLng(ll); c.setRadius(f.sigma_m); } else {
    c = L.circle(ll, { radius: f.sigma_m, color: "#ff8c1a", weight: 1, fillOpacity: 0.08, interactive: false }).addTo(map);
    sar.circles.set(f.id, c);
  }
}

function removeFind(id) {
  for (const layers of [sar.markers, sar.circles]) { const l = layers.get(id); if (l) { l.remove(); layers.delete(id); } }
  sar.finds.delete(id);
}

function renderList() {
  const list = document.getElementById("find-list");
  list.replaceChildren();
  const finds = [...sar.finds.values()].sort((a, b) => Date.parse(b.last_seen_at) - Date.parse(a.last_seen_at));
  document.getElementById("find-count").textContent = `${finds.length}`;
  document.getElementById("status").textContent = finds.length ? `${finds.length} finds` : "no finds yet";
  document.getElementById("status").className = "pill ok";
  for (const f of finds) {
    const li = el("li", `Find ${f.id}${isTentative(f) ? " (tentative)" : ""}${f.posture ? ` · ${f.posture}` : ""} · ${f.drones.join(", ")} · last ${new Date(f.last_seen_at).toLocaleTimeString()} · ±${fmt(f.sigma_m, 1)} m`);
    li.dataset.id = f.id;
    li.onclick = () => select(f.id);
    list.append(li);
  }
}

async function select(id) {
  const f = sar.finds.get(id);
  if (!f) return;
  sar.selected = id;
  document.getElementById("find-detail").hidden = false;
  document.getElementById("fd-id").textContent = id;
  const coords = `${fmt(f.lat, 6)}, ${fmt(f.lon, 6)}`;
  document.getElementById("fd-coords").textContent = coords;
  document.getElementById("fd-copy").onclick = () => navigator.clipboard && navigator.clipboard.writeText(coords);
  document.getElementById("fd-meta").textContent =
    `${isTentative(f) ? "tentative: a glimpse of one drone · " : ""}${f.posture ? `${f.posture} · ` : ""}±${fmt(f.sigma_m, 1)} m (1 sigma) · alt ${fmt(f.alt, 1)} m · ${f.sightings} sightings by ${f.drones.join(", ")} · ` +
    `first ${new Date(f.first_seen_at).toLocaleString()} · last ${new Date(f.last_seen_at).toLocaleString()} · confidence ${fmt(f.confidence, 2)}`;
  const sightings = document.getElementById("fd-sightings");
  sightings.replaceChildren(...f.tracks.map(([session, track, t]) => el("li", `session ${session.slice(0, 8)} track ${track} · ${new Date(t * 1000).toLocaleTimeString()}`)));
  const img = document.getElementById("fd-crop"), none = document.getElementById("fd-crop-none");
  try { img.src = await blobUrl(`/api/v1/finds/${id}/crop.jpg`, "crop"); img.hidden = false; none.hidden = true; }
  catch (e) { img.hidden = true; none.hidden = false; }
}

async function loadPaths() {
  let body;
  try { body = await api("/api/v1/sessions?limit=100"); } catch (e) { return; }
  for (const s of body.sessions || []) {
    let gj;
    try { gj = await api(`/api/v1/sessions/${s.id}/path.geojson`); } catch (e) { continue; }
    const line = (gj.features || []).find((f) => f.geometry && f.geometry.type === "LineString");
    if (!line) continue;
    const lls = line.geometry.coordinates.map(([lon, lat]) => at(lat, lon));
    const old = sar.paths.get(s.id);
    if (old) old.setLatLngs(lls); else sar.paths.set(s.id, L.polyline(lls, { color: "#58a6ff", weight: 2, className: "drone-path" }).bindTooltip(`${s.drone_id} (${s.id.slice(0, 8)})`).addTo(map));
  }
}

async function loadFinds() {
  let body;
  try { body = await api("/api/v1/finds"); } catch (e) { return false; }
  for (const f of body.finds) drawFind(f);
  renderList();
  return true;
}

function fit() {
  const layers = [...sar.markers.values(), ...sar.paths.values()];
  if (layers.length) map.fitBounds(L.featureGroup(layers).getBounds().pad(0.2), { maxZoom: 4 });
  drawGrid();
}

function live() {
  const ctl = new AbortController();
  readEvents("/api/v1/events", ctl.signal, (kind, data) => {
    if (kind !== "find") return;
    const ev = JSON.parse(data).payload;
    if (ev.merged_from) removeFind(ev.merged_from);
    drawFind(ev.find);
    renderList();
    if (sar.selected === ev.find.id) select(ev.find.id);
  }).catch(() => {}).finally(() => setTimeout(live, 2000));
}

async function onToken() {
  if (await loadFinds()) { await loadPaths(); fit(); }
}

setup().then(async () => {
  await onToken();
  live();
  // Paths grow as drones fly; finds come live.
  setInterval(loadPaths, 5000);
});

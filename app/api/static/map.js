/* ecoroute map page: Leaflet (map), Leaflet.PolylineOffset (side-by-side lines),
 * Leaflet.TextPath (road names along roads) and uPlot (profile charts), all vendored.
 *
 * It calls the published API only: GET /regions, /vehicles, /basemap, /edges,
 * /edges/{u}/{v}/energy; POST /route and /route/profiles; and GET /route/v1 (OSRM's
 * route service) for the GPX and GeoJSON downloads. Route fields are read
 * defensively (a field the server does not send is shown as "–").
 */
"use strict";

const $ = (id) => document.getElementById(id);
const ROUTE_COLORS = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#1f78b4",
                      "#e6ab02", "#a6761d", "#666666", "#66a61e", "#b15928"];
const OSM_TILES = "https://tile.openstreetmap.org/{z}/{x}/{y}.png";

/** Everything the page knows; on window for the browser test and the console. */
const state = {
  regions: [], vehicles: [], region: null,
  origin: null, destination: null,       // [lat, lon] as clicked or typed
  result: null, request: null, profiles: null, profilesError: null, selected: 0,
  edges: [], edgeIndex: new Map(), colourBy: "energy", mode: "points",
  seq: 0, edgeSeq: 0, charts: [], pending: 0, errors: [],
};
window.ecoroute = state;

/* ------------------------------------------------------------------ API */

class ApiError extends Error {
  constructor(message, status) { super(message); this.status = status; }
}

/** fetch + JSON; a non-2xx answer becomes an ApiError whose message is the server's words. */
async function api(method, url, body) {
  state.pending += 1;
  try {
    let resp;
    try {
      resp = await fetch(url, {
        method,
        headers: body ? { "content-type": "application/json" } : {},
        body: body ? JSON.stringify(body) : undefined,
      });
    } catch (e) {
      throw new ApiError(`cannot reach the ecoroute server (${e.message})`, 0);
    }
    const text = await resp.text();
    let payload = null;
    try { payload = text ? JSON.parse(text) : null; } catch (e) { payload = null; }
    if (!resp.ok) {
      const err = new ApiError(describeError(resp, payload, text), resp.status);
      state.errors.push({ url, status: resp.status, message: err.message });
      throw err;
    }
    return payload;
  } finally {
    state.pending -= 1;
  }
}

function describeError(resp, payload, text) {
  const d = payload && payload.detail;
  if (Array.isArray(d) && d.length) {
    return d.map((x) => {
      const field = (x.loc || []).filter((p) => !["body", "query", "path"].includes(p)).join(".");
      const msg = String(x.msg);
      return field && !msg.startsWith(`${field}:`) ? `${field}: ${msg}` : msg;
    }).join("; ");
  }
  if (typeof d === "string") return d;
  const extra = text && !payload ? `: ${text.slice(0, 200)}` : "";
  return `the server answered ${resp.status} ${resp.statusText}${extra}`;
}

/* -------------------------------------------------------------- helpers */

const esc = (s) => String(s).replace(/[&<>"']/g, (c) => (
  { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
const num = (x) => typeof x === "number" && Number.isFinite(x);
const fmt = (x, digits) => (num(x) ? x.toFixed(digits) : "–");
const pct = (x) => (num(x) ? `${x >= 0 ? "" : "−"}${Math.abs(x).toFixed(1)} %` : "–");

function status(html, kind) {
  const el = $("status");
  el.className = kind || "";
  el.innerHTML = html;
}

function showError(what, err) {
  status(`<b>${esc(what)}:</b> ${esc(err.message)}`, "error");
}

/** "lat, lon" (or "lat lon") in degrees -> [lat, lon], or a message saying what is wrong. */
function parseLatLon(text) {
  const parts = text.trim().split(/[\s,;]+/).filter(Boolean).map(Number);
  if (parts.length !== 2 || !parts.every(Number.isFinite)) {
    return { error: "type two numbers: latitude, longitude (e.g. 42.5063, 1.5218)" };
  }
  const [lat, lon] = parts;
  if (lat < -90 || lat > 90) return { error: `latitude ${lat} is outside −90…90` };
  if (lon < -180 || lon > 180) return { error: `longitude ${lon} is outside −180…180` };
  return { value: [lat, lon] };
}
const showLatLon = (p) => `${p[0].toFixed(5)}, ${p[1].toFixed(5)}`;

/** Metres per screen pixel at a latitude and zoom (Web Mercator). */
const metresPerPixel = (lat, zoom) => 40075016.686 * Math.cos(lat * Math.PI / 180) / 2 ** (zoom + 8);

/** Piecewise-linear colour scale over [value, "#rrggbb"] stops. */
function scaleColour(stops, x) {
  if (!num(x)) return "#999999";
  if (x <= stops[0][0]) return stops[0][1];
  for (let i = 1; i < stops.length; i++) {
    if (x <= stops[i][0]) {
      const [x0, c0] = stops[i - 1], [x1, c1] = stops[i];
      const t = (x - x0) / (x1 - x0);
      const a = parseInt(c0.slice(1), 16), b = parseInt(c1.slice(1), 16);
      const ch = (s) => Math.round(((a >> s) & 255) * (1 - t) + ((b >> s) & 255) * t);
      return `rgb(${ch(16)},${ch(8)},${ch(0)})`;
    }
  }
  return stops[stops.length - 1][1];
}

/* Energy per km (a Leaf on a flat road at 50 km/h uses ~0.12 kWh/km; downhill regenerates). */
const COLOURINGS = {
  energy: {
    title: "Energy per road, kWh/km",
    stops: [[-0.3, "#2166ac"], [-0.05, "#92c5de"], [0.1, "#fee090"], [0.25, "#fc8d59"],
            [0.5, "#d73027"], [0.8, "#67000d"]],
    ticks: [-0.3, 0, 0.1, 0.25, 0.5, 0.8],
    value: (p) => (num(p.energy_kwh) && p.length_m > 0 ? (p.energy_kwh / p.length_m) * 1000 : null),
    hint: "blue regenerates, red costs most (selected vehicle and driver)",
  },
  grade: {
    title: "Road grade, %",
    stops: [[-12, "#2166ac"], [-4, "#92c5de"], [0, "#e6e6e6"], [4, "#fdae61"], [12, "#b2182b"]],
    ticks: [-12, -4, 0, 4, 12],
    value: (p) => (num(p.grade) ? p.grade * 100 : null),
    hint: "in the direction of travel; each direction drawn on its own side",
  },
};

/* ------------------------------------------------------------------ map */

/* Offset lines are drawn from the projected points thinned to about the offset first: a
 * bend tighter than the offset would otherwise fold the offset line into a loop (the
 * plugin offsets every vertex; Andorra's hairpins and dense town streets have many). */
const offsetPoints = L.PolylineOffset.offsetPoints.bind(L.PolylineOffset);
L.PolylineOffset.offsetPoints = (pts, offset) =>
  offsetPoints(L.LineUtil.simplify(pts, Math.min(Math.abs(offset), 8) * 0.8), offset);

const map = L.map("map", { zoomSnap: 0.5, minZoom: 7, maxZoom: 19, zoomControl: true });
state.map = map;
map.attributionControl.setPrefix('<a href="https://leafletjs.com">Leaflet</a>');
map.attributionControl.addAttribution("map data © OpenStreetMap contributors (ODbL)");
for (const [pane, z] of [["basemap", 250], ["energy", 380], ["routes", 420], ["roadlabels", 430],
                         ["placelabels", 440], ["snap", 460]]) {
  map.createPane(pane).style.zIndex = z;
}
const baseRenderer = L.canvas({ pane: "basemap", padding: 0.4 });
const energyRenderer = L.canvas({ pane: "energy", padding: 0.4, tolerance: 5 });
// Routes and labels in SVG: a few elements, and each one is a DOM node the test can see.
const routeRenderer = L.svg({ pane: "routes", padding: 0.4 });
const labelRenderer = L.svg({ pane: "roadlabels", padding: 0.4 });

const regionBase = L.layerGroup();                     // drawn from GET /basemap
const osmTiles = L.tileLayer(OSM_TILES, {
  maxZoom: 19, attribution: "© OpenStreetMap contributors", crossOrigin: true,
});
osmTiles.on("tileerror", () => {
  if (!osmTiles.warned) {
    osmTiles.warned = true;
    status("OpenStreetMap tiles cannot be loaded here (no internet?): choose “Region map” "
      + "in the layer switcher to draw the region from its own extract.", "error");
  }
});
osmTiles.on("tileload", () => { osmTiles.warned = false; });
const energyLayer = L.layerGroup();                    // graph edges coloured by energy/grade
const roadLabels = L.layerGroup();
const placeLabels = L.layerGroup();
const routeLayer = L.layerGroup().addTo(map);
const snapLayer = L.layerGroup().addTo(map);
const inspectLayer = L.layerGroup().addTo(map);
regionBase.addTo(map);
energyLayer.addTo(map);
roadLabels.addTo(map);
placeLabels.addTo(map);

L.control.scale({ metric: true, imperial: false, maxWidth: 160 }).addTo(map);
const layerControl = L.control.layers(
  { "Region map (from its OSM extract)": regionBase,
    "OpenStreetMap tiles (needs internet)": osmTiles },
  { "Energy colouring of roads": energyLayer, "Road names": roadLabels,
    "Place names": placeLabels },
  { collapsed: false, position: "topright" },
).addTo(map);

/* Basemap styling: OpenStreetMap-like colours, widths growing with the zoom. */
const LANDUSE_FILL = {
  forest: "#add19e", residential: "#e0dfdf", commercial: "#f2dad9", industrial: "#ebdbe8",
  farmland: "#eef0d5", grass: "#cdebb0", park: "#c8facc", cemetery: "#aacbaf",
  rock: "#e8e0d8", wetland: "#d6e5c8", beach: "#fff1ba",
};
const ROAD = {  // fill colour, casing colour, width (px) at zoom 16
  motorway: ["#e892a2", "#c24e6b", 9], trunk: ["#f9b29c", "#c84e2f", 9],
  primary: ["#fcd6a4", "#a06b00", 8], secondary: ["#f7fabf", "#707d05", 7.5],
  tertiary: ["#ffffff", "#8f8f8f", 7], minor: ["#ffffff", "#aaaaaa", 5.5],
  service: ["#ffffff", "#b5b5b5", 3], track: ["#a87b3c", null, 1.5], path: ["#f08070", null, 1.2],
};
const widthAt = (w16, z) => Math.max(0.6, w16 * 2 ** ((z - 16) * 0.55));
let baseLayers = null;  // the GeoJSON layers of the current basemap, restyled on zoom

function drawBasemap(fc) {
  state.basemapFeatures = fc.features.length;
  regionBase.clearLayers(); roadLabels.clearLayers(); placeLabels.clearLayers();
  const by = { landuse: [], water: [], waterway: [], building: [], railway: [], road: [],
               place: [], label: [] };
  for (const f of fc.features) (by[f.properties.layer] || []).push(f);
  const gj = (features, style) => L.geoJSON({ type: "FeatureCollection", features },
    { renderer: baseRenderer, interactive: false, style });
  const z = () => map.getZoom();
  const minorRoads = by.road.filter((f) => ["track", "path"].includes(f.properties.class));
  const roads = by.road.filter((f) => !["track", "path"].includes(f.properties.class));
  baseLayers = {
    landuse: gj(by.landuse, (f) => ({ stroke: false, fillOpacity: 1,
                                      fillColor: LANDUSE_FILL[f.properties.class] || "#e8e8e8" })),
    water: gj(by.water, () => ({ stroke: false, fillColor: "#aad3df", fillOpacity: 1 })),
    waterway: gj(by.waterway, (f) => ({ color: "#8cc4d6", weight:
      f.properties.class === "river" ? widthAt(5, z()) : f.properties.class === "coastline"
        ? 2 : widthAt(2, z()) })),
    building: gj(by.building, () => ({ color: "#c4b6ab", weight: 0.7, fillColor: "#d9d0c9",
                                       fillOpacity: 1 })),
    railway: gj(by.railway, () => ({ color: "#777", weight: 1.5, dashArray: "6 4" })),
    paths: gj(minorRoads, (f) => ({ color: ROAD[f.properties.class][0],
                                    weight: widthAt(ROAD[f.properties.class][2], z()),
                                    dashArray: "4 3" })),
    casing: gj(roads, (f) => ({ color: ROAD[f.properties.class][1], lineCap: "round",
                                weight: widthAt(ROAD[f.properties.class][2], z()) + 2,
                                opacity: f.properties.tunnel ? 0.4 : 1 })),
    fill: gj(roads, (f) => ({ color: ROAD[f.properties.class][0], lineCap: "round",
                              weight: widthAt(ROAD[f.properties.class][2], z()),
                              opacity: f.properties.tunnel ? 0.5 : 1 })),
  };
  for (const name of ["landuse", "water", "waterway", "railway", "paths", "casing", "fill"]) {
    regionBase.addLayer(baseLayers[name]);
  }
  for (const f of by.place) {
    const [lon, lat] = f.geometry.coordinates;
    const m = L.marker([lat, lon], {
      pane: "placelabels", interactive: false, keyboard: false,
      icon: L.divIcon({ className: "", iconSize: null,
        html: `<div class="place-label ${esc(f.properties.class)}">${esc(f.properties.name)}</div>` }),
    });
    m.placeClass = f.properties.class;
    placeLabels.addLayer(m);
  }
  labelLines = by.label.map((f) => {
    const line = L.polyline(f.geometry.coordinates.map(([lon, lat]) => [lat, lon]), {
      renderer: labelRenderer, interactive: false, opacity: 0, weight: 1 });
    line.labelName = f.properties.name;
    line.labelLength = f.properties.length_m;
    return line;
  });
  restyleForZoom();
}
let labelLines = [];

const PLACE_MIN_ZOOM = { city: 8, town: 10, village: 12.5, suburb: 12.5, hamlet: 14.5,
                         neighbourhood: 14.5, locality: 15 };

/** Widths, which layers show, and which road names fit, for the current zoom. */
function restyleForZoom() {
  const z = map.getZoom();
  if (baseLayers) {
    for (const name of ["waterway", "paths", "casing", "fill"]) baseLayers[name].setStyle(baseLayers[name].options.style);
    const show = (layer, on) => (on ? regionBase.addLayer(layer) : regionBase.removeLayer(layer));
    show(baseLayers.building, z >= 15);
    show(baseLayers.paths, z >= 14);
    if (z >= 15) baseLayers.building.bringToBack();
    baseLayers.waterway.bringToBack(); baseLayers.water.bringToBack(); baseLayers.landuse.bringToBack();
  }
  // Place names by importance (the basemap lists them largest first); one that would
  // overlap a name already shown is hidden at this zoom.
  const shown = [];
  placeLabels.eachLayer((m) => {
    const el = m.getElement && m.getElement();
    if (!el) return;
    el.style.display = z >= (PLACE_MIN_ZOOM[m.placeClass] || 15) ? "" : "none";
    if (el.style.display) return;
    const r = el.firstChild.getBoundingClientRect();
    const hit = shown.some((q) => r.left < q.right + 4 && q.left < r.right + 4
      && r.top < q.bottom + 2 && q.top < r.bottom + 2);
    if (hit) el.style.display = "none"; else shown.push(r);
  });
  // A road name is set along its line only where the line is longer than the text.
  const lat = map.getCenter().lat, mpp = metresPerPixel(lat, z);
  for (const line of labelLines) {
    const fits = z >= 14.5 && line.labelLength / mpp > line.labelName.length * 6.5 + 40;
    if (fits && !roadLabels.hasLayer(line)) {
      roadLabels.addLayer(line);
      line.setText(line.labelName, { center: true, offset: 4, attributes: { class: "road-label" } });
    } else if (!fits && roadLabels.hasLayer(line)) {
      roadLabels.removeLayer(line);
    }
  }
  updateEnergyOffsets();
}
map.on("zoomend", restyleForZoom);
map.on("zoomend", () => { if (state.result) drawRoutes(); });
placeLabels.on("add", () => setTimeout(restyleForZoom, 0));

/* --------------------------------------------------- energy colouring */

function edgeStyle(p) {
  const c = COLOURINGS[state.colourBy];
  const z = map.getZoom();
  return {
    renderer: energyRenderer, color: scaleColour(c.stops, c.value(p)),
    weight: z >= 15 ? 2.5 : z >= 13 ? 2.2 : 1.8,
    opacity: state.result ? 0.45 : 0.9,
    // Each direction of a two-way road on its own side (drivers keep right).
    offset: z >= 15 ? 2 : 0,
  };
}

async function loadEdges() {
  const seq = ++state.edgeSeq;
  const r = state.region;
  energyLayer.clearLayers(); state.edges = []; state.edgeIndex = new Map();
  const q = new URLSearchParams({ region: r.name, bbox: r.bbox.join(","), ...drivingParams() });
  let fc;
  try {
    fc = await api("GET", `/edges?${q}`);
  } catch (e) {
    if (seq === state.edgeSeq) {
      legend.setNote(`Energy colouring unavailable: ${e.message}`);
    }
    return;
  }
  if (seq !== state.edgeSeq) return;
  state.edges = fc.features;
  for (const f of fc.features) {
    const p = f.properties;
    const line = L.polyline(f.geometry.coordinates.map(([lon, lat]) => [lat, lon]), edgeStyle(p));
    line.feature = f;
    line.on("click", (ev) => {
      if (state.mode !== "inspect") return;  // the map's click handler sets a point
      L.DomEvent.stop(ev);
      inspectEdge(p, ev.latlng);
    });
    state.edgeIndex.set(`${p.u},${p.v},${p.key}`, f);
    energyLayer.addLayer(line);
  }
  legend.setNote(`${fc.features.length} road edges of the routing graph`);
}

function restyleEdges() {
  energyLayer.eachLayer((l) => l.setStyle(edgeStyle(l.feature.properties)));
}
let lastOffsetZoomBand = null;
function updateEnergyOffsets() {
  const band = map.getZoom() >= 15;
  if (band === lastOffsetZoomBand) return;
  lastOffsetZoomBand = band;
  energyLayer.eachLayer((l) => l.setOffset(band ? 2 : 0));
  restyleEdges();
}

/* Legend: colour bar for the current colouring, with a kWh/km | grade switch. */
const legend = L.control({ position: "bottomright" });
legend.onAdd = function () {
  const div = L.DomUtil.create("div", "legend");
  div.id = "legend";
  L.DomEvent.disableClickPropagation(div);
  this.div = div;
  this.note = "";
  this.render();
  return div;
};
legend.render = function () {
  const c = COLOURINGS[state.colourBy];
  const lo = c.stops[0][0], hi = c.stops[c.stops.length - 1][0];
  const at = (v) => ((v - lo) / (hi - lo)) * 100;
  const gradient = c.stops.map(([v, col]) => `${col} ${at(v).toFixed(1)}%`).join(", ");
  const ticks = c.ticks.map((v) => `<span style="left:${at(v).toFixed(1)}%">${v}</span>`).join("");
  this.div.innerHTML = `
    <div class="title">${esc(c.title)}</div>
    <div class="bar" style="background: linear-gradient(to right, ${gradient})"></div>
    <div class="ticks">${ticks}</div>
    <div class="switch">colour by
      <label><input type="radio" name="colour" value="energy" ${state.colourBy === "energy" ? "checked" : ""}> kWh/km</label>
      <label><input type="radio" name="colour" value="grade" ${state.colourBy === "grade" ? "checked" : ""}> grade</label>
    </div>
    <div class="hint">${esc(c.hint)}</div>
    <div class="hint" id="legend-note">${esc(this.note)}</div>`;
  for (const input of this.div.querySelectorAll("input[name=colour]")) {
    input.addEventListener("change", () => { state.colourBy = input.value; this.render(); restyleEdges(); });
  }
};
legend.setNote = function (text) { this.note = text; const el = $("legend-note"); if (el) el.textContent = text; };
legend.addTo(map);

/* ------------------------------------------------------- edge inspection */

const STOP_WORDS = { signal: "traffic signal", stop: "stop sign", give_way: "give way",
                     roundabout: "roundabout entry" };

function heading(a, b) {  // degrees, lon/lat pairs, local flat approximation
  const k = Math.cos(((a[1] + b[1]) / 2) * Math.PI / 180);
  return Math.atan2((b[0] - a[0]) * k, b[1] - a[1]) * 180 / Math.PI;
}

/** left/right/straight of a turn from edge feature f into edge g (both known locally). */
function turnWord(f, g) {
  if (!f || !g) return "";
  const c = f.geometry.coordinates, d = g.geometry.coordinates;
  let delta = heading(d[0], d[1]) - heading(c[c.length - 2], c[c.length - 1]);
  delta = ((delta + 540) % 360) - 180;
  const a = Math.abs(delta), side = delta > 0 ? "right" : "left";
  if (a < 25) return "straight on";
  if (a < 60) return `slight ${side}`;
  if (a < 150) return side;
  return "U-turn";
}

async function inspectEdge(p, latlng) {
  inspectLayer.clearLayers();
  const f = state.edgeIndex.get(`${p.u},${p.v},${p.key}`);
  if (f) {
    L.polyline(f.geometry.coordinates.map(([lon, lat]) => [lat, lon]), {
      renderer: routeRenderer, color: "#000", weight: 9, opacity: 0.35, interactive: false,
      className: "inspected-edge" }).addTo(inspectLayer);
  }
  const popup = L.popup({ maxWidth: 320 }).setLatLng(latlng).setContent("Loading…").openOn(map);
  const q = new URLSearchParams({ region: state.region.name, key: p.key, ...drivingParams() });
  try {
    const e = await api("GET", `/edges/${p.u}/${p.v}/energy?${q}`);
    const html = edgeCard(e, p);
    popup.setContent(html);
    $("inspector").innerHTML = html;
    for (const b of document.querySelectorAll(".edge-card button[data-u]")) {
      b.addEventListener("click", () => {
        const g = state.edgeIndex.get(`${b.dataset.u},${b.dataset.v},${b.dataset.key}`);
        if (g) inspectEdge(g.properties, latlng);
      });
    }
  } catch (err) {
    const html = `<div class="edge-card"><b>Road ${p.u} → ${p.v}:</b> ${esc(err.message)}</div>`;
    popup.setContent(html);
    $("inspector").innerHTML = html;
  }
}

function edgeCard(e, p) {
  const kwhPerKm = e.length_m > 0 ? (e.energy_kwh / e.length_m) * 1000 : null;
  const here = state.edgeIndex.get(`${e.u},${e.v},${e.key}`);
  const turns = (e.turns || []).map((t) => {
    const next = [...state.edgeIndex.values()].find((g) => g.properties.u === e.v
      && g.properties.v === t.to && g.properties.key === t.to_key);
    return `<tr><td>${esc(turnWord(here, next) || "to node " + t.to)}${next && next.properties.highway ? ` <small>(${esc(next.properties.highway)})</small>` : ""}</td>
      <td>${fmt(t.extra_energy_kwh * 1000, 1)} Wh</td><td>${fmt(t.extra_time_s, 1)} s</td></tr>`;
  }).join("");
  const reverse = [...state.edgeIndex.values()].find((g) => g.properties.u === e.v && g.properties.v === e.u);
  return `<div class="edge-card">
    <h4>${esc(p.highway || "road")} · OSM ${e.u} → ${e.v}${e.key ? ` (key ${e.key})` : ""}</h4>
    <table>
      <tr><td>Energy (driving along it)</td><td><b>${fmt(e.energy_kwh * 1000, 1)} Wh</b> (${fmt(kwhPerKm, 3)} kWh/km)</td></tr>
      <tr><td>Time</td><td>${fmt(e.time_s, 1)} s</td></tr>
      <tr><td>Length</td><td>${fmt(e.length_m, 0)} m</td></tr>
      <tr><td>Grade</td><td>${fmt(e.grade * 100, 1)} %</td></tr>
      <tr><td>Speed limit / cruise</td><td>${fmt(e.speed_kph, 0)} / ${fmt(e.cruise_speed_kph, 0)} km/h</td></tr>
      <tr><td>At its end</td><td>${esc(e.end_stop ? STOP_WORDS[e.end_stop] || e.end_stop : "no stop")}</td></tr>
    </table>
    <table class="turns"><tr><td><b>Turn out of it</b></td><td><b>extra energy</b></td><td><b>extra time</b></td></tr>
      ${turns || '<tr><td colspan="3">no turn (dead end)</td></tr>'}</table>
    ${reverse ? `<button type="button" data-u="${reverse.properties.u}" data-v="${reverse.properties.v}" data-key="${reverse.properties.key}">Other direction</button>` : "<small>one-way</small>"}
  </div>`;
}

/* ------------------------------------------------------- origin / destination */

const endpointIcon = (letter) => L.divIcon({
  className: "", iconSize: [26, 26], iconAnchor: [13, 30],
  html: `<div class="endpoint-icon endpoint-${letter.toLowerCase()}"><span>${letter}</span></div>`,
});
const markers = {
  origin: L.marker([0, 0], { icon: endpointIcon("A"), draggable: true, autoPan: true, title: "origin (drag to move)" }),
  destination: L.marker([0, 0], { icon: endpointIcon("B"), draggable: true, autoPan: true, title: "destination (drag to move)" }),
};
for (const which of ["origin", "destination"]) {
  markers[which].on("dragend", () => {
    const ll = markers[which].getLatLng();
    setPoint(which, [ll.lat, ll.lng]);
    route();
  });
}

function setPoint(which, latlon) {
  state[which] = latlon;
  const input = $(which);
  input.classList.remove("invalid");
  if (!latlon) { markers[which].remove(); input.value = ""; return; }
  input.value = showLatLon(latlon);
  markers[which].setLatLng(latlon).addTo(map);
}

map.on("click", (ev) => {
  if (state.mode !== "points") return;
  const p = [ev.latlng.lat, ev.latlng.lng];
  if (!state.origin || (state.origin && state.destination)) {
    setPoint("origin", p); setPoint("destination", null); clearRoutes();
    status("Origin set. Click the destination.");
  } else {
    setPoint("destination", p);
    route();
  }
});

function readTypedPoints() {
  let ok = true;
  for (const which of ["origin", "destination"]) {
    const input = $(which);
    if (!input.value.trim()) { ok = false; continue; }
    const parsed = parseLatLon(input.value);
    if (parsed.error) {
      input.classList.add("invalid");
      status(`<b>${which === "origin" ? "Origin" : "Destination"}:</b> ${esc(parsed.error)}`, "error");
      return false;
    }
    setPoint(which, parsed.value);
  }
  if (!ok) status("Set both an origin and a destination (click the map or type lat, lon).", "error");
  return ok;
}

/* ------------------------------------------------------------------ routing */

function drivingParams() {
  const p = { vehicle: $("vehicle").value, max_accel: $("accel").value, signals: $("signals").value };
  if (p.signals === "expected") p.p_red = $("p_red").value;
  return p;
}

function routeRequest() {
  const d = drivingParams();
  const body = {
    origin: { lat: state.origin[0], lon: state.origin[1] },
    destination: { lat: state.destination[0], lon: state.destination[1] },
    region: state.region.name, vehicle: d.vehicle, max_accel: Number(d.max_accel),
    signals: d.signals, k: Number($("k").value),
  };
  if (d.p_red !== undefined) body.p_red = Number(d.p_red);
  if ($("soc").value !== "") {
    body.soc_start_pct = Number($("soc").value);
    if ($("reserve").value !== "") body.soc_reserve_pct = Number($("reserve").value);
    if ($("charging").checked) body.charging = "plan";
  }
  return body;
}

/* ------------------------------------------------------------- downloads */

/** Our options that GET /route/v1 takes as extra query parameters (static/osrm_pages.js). */
const OSRM_OPTIONS = window.ecorouteOsrm.OSRM_OPTIONS;

/** The GET /route/v1 URL of a POST /route body's query, as a `format` (gpx, geojson)
 * download: same points, vehicle (the profile), options and number of routes. */
function downloadUrl(body, format) {
  const coords = [body.origin, body.destination].map((p) => `${p.lon},${p.lat}`).join(";");
  const q = new URLSearchParams({ format, alternatives: body.k > 1 ? String(body.k - 1) : "false" });
  for (const key of OSRM_OPTIONS) if (body[key] != null) q.set(key, body[key]);
  return `/route/v1/${encodeURIComponent(body.vehicle || "driving")}/${coords}?${q}`;
}

/** Download links for the routes shown (the request that gave them), or none. */
function showDownloads(body) {
  $("downloads").hidden = !body;
  if (!body) return;
  $("dl-gpx").href = downloadUrl(body, "gpx");
  $("dl-geojson").href = downloadUrl(body, "geojson");
  $("dl-note").textContent = routesOf().some((r) => r.charging)
    ? "Routes without the charging stops: the OSRM route service does not plan them." : "";
}

function clearRoutes() {
  state.result = null; state.request = null; state.profiles = null; state.profilesError = null;
  showDownloads(null);
  routeLayer.clearLayers(); snapLayer.clearLayers(); hoverMarker.remove();
  $("routes").tBodies[0].innerHTML = ""; $("route-notes").innerHTML = ""; $("snaps").innerHTML = "";
  destroyCharts(); $("charts-title").textContent = "";
  document.body.classList.remove("has-result");
  map.invalidateSize();
  restyleEdges();
}

async function route() {
  if (!state.origin || !state.destination || !state.region) return;
  const seq = ++state.seq;
  const body = routeRequest();
  clearRoutes();
  status("Routing…", "busy");
  $("go").disabled = true;
  // Both requests at once: the profiles endpoint routes the same body the same way.
  const routesP = api("POST", "/route", body);
  const profilesP = api("POST", "/route/profiles", { ...body, max_points: 1200 });
  profilesP.catch(() => {});  // handled below, after the routes
  let res;
  try {
    res = await routesP;
  } catch (e) {
    if (seq === state.seq) { showError("No route", e); $("go").disabled = false; }
    return;
  }
  if (seq !== state.seq) return;
  $("go").disabled = false;
  state.result = res;
  state.request = body;
  state.selected = 0;
  shareLink();
  showDownloads(body);
  document.body.classList.add("has-result");
  map.invalidateSize();
  restyleEdges();
  showSnaps(res.snap);
  drawRoutes();
  fitRoutes();
  fillTable();
  summarise(res);
  try {
    const prof = await profilesP;
    if (seq !== state.seq) return;
    state.profiles = prof.routes || [];
  } catch (e) {
    if (seq !== state.seq) return;
    state.profilesError = e;
  }
  drawCharts();
}

const routesOf = () => (state.result && Array.isArray(state.result.routes) ? state.result.routes : []);
const routeColour = (i) => ROUTE_COLORS[i % ROUTE_COLORS.length];

/** Problems a route is marked with: infeasible, or any warning the server attaches. */
function routeProblems(r) {
  const out = [];
  if (r.feasible === false) out.push(r.message || "the vehicle cannot follow this route's speed profile");
  else if (r.reachable === false) out.push(r.message || "the battery falls below the reserve on the way");
  for (const key of ["warnings", "warning"]) {
    const w = r[key];
    for (const item of Array.isArray(w) ? w : w ? [w] : []) {
      out.push(typeof item === "string" ? item : item.message || JSON.stringify(item));
    }
  }
  return out;
}

/** The problems that make a route not drivable as planned (not the battery's reach). */
const driveProblems = (r) => routeProblems({ ...r, reachable: undefined });

function drawRoutes() {
  routeLayer.clearLayers();
  const routes = routesOf();
  const order = routes.map((_, i) => i).filter((i) => i !== state.selected);
  order.push(state.selected);  // the selected route last: on top
  let side = 0;
  for (const i of order) {
    const r = routes[i];
    if (!r || !r.geometry || !Array.isArray(r.geometry.coordinates)) continue;
    const latlngs = r.geometry.coordinates.map(([lon, lat]) => [lat, lon]);
    const sel = i === state.selected;
    // Unselected routes sit beside the selected one where they share a road: alternate
    // sides, further out for each pair, so every route stays visible.
    // The first pair just clear of the selected line; further pairs closer together at
    // low zoom, where wide offsets would wander off the roads.
    const scale = Math.min(1, Math.max(0.5, (map.getZoom() - 11) / 4));
    const offset = sel ? 0 : (side % 2 ? -1 : 1) * (8 + 5 * scale * Math.floor(side++ / 2));
    const bad = driveProblems(r).length > 0;
    L.polyline(latlngs, { renderer: routeRenderer, color: "#ffffff", weight: sel ? 11 : 7.5,
      opacity: 0.95, offset, interactive: false, lineJoin: "round",
      className: "route-casing" }).addTo(routeLayer);
    const line = L.polyline(latlngs, {
      renderer: routeRenderer, color: routeColour(i), weight: sel ? 7 : 4.5, opacity: 1,
      offset, lineJoin: "round", dashArray: bad ? "14 7" : null,
      className: `route-line route-${i + 1}${sel ? " selected" : ""}${bad ? " infeasible" : ""}`,
    });
    line.bindTooltip(`Route ${esc(r.rank ?? i + 1)}: ${fmt(r.energy_kwh, 3)} kWh predicted, `
      + `${fmt(r.ttt_s / 60, 1)} min${bad ? " · ⚠ not drivable as planned" : ""}`, { sticky: true });
    line.on("click", (ev) => { L.DomEvent.stop(ev); select(i); });
    if (sel) line.on("mousemove", (ev) => hoverFromMap(ev.latlng));
    line.addTo(routeLayer);
    if (sel) {
      for (const [k, stop] of (r.charge_stops || []).entries()) {
        const st = stop.station || {};
        L.circleMarker([st.lat, st.lon], { pane: "snap", radius: 8, color: "#000", weight: 2,
          fillColor: "#1a9850", fillOpacity: 1, className: "charge-marker" })
          .bindTooltip(`⚡ ${k + 1}: ${esc(st.name || st.id || "station")}, ${fmt(stop.charge_s / 60, 1)} min`)
          .addTo(routeLayer);
      }
    }
  }
}

/** Bring the routes and both points into view unless they are in view already. */
function fitRoutes() {
  const b = L.latLngBounds([state.origin, state.destination]);
  for (const r of routesOf()) {
    for (const [lon, lat] of (r.geometry && r.geometry.coordinates) || []) b.extend([lat, lon]);
  }
  if (!b.isValid()) return;
  // Fit when the routes leave the view (less the corners under the layer switcher and
  // the legend), or fill under a third of it (clicked at region zoom).
  const size = map.getSize();
  const v = L.latLngBounds(map.containerPointToLatLng([50, 40]),
                           map.containerPointToLatLng([size.x - 280, size.y - 30]));
  const small = b.getEast() - b.getWest() < (v.getEast() - v.getWest()) / 3
    && b.getNorth() - b.getSouth() < (v.getNorth() - v.getSouth()) / 3;
  // Room on the right for the layer switcher and the legend.
  if (!v.contains(b) || small) {
    map.fitBounds(b, { paddingTopLeft: [50, 40], paddingBottomRight: [280, 30], maxZoom: 16 });
  }
}

function stopsText(s) {
  if (num(s)) return { total: s, detail: "" };
  if (!s || typeof s !== "object") return { total: null, detail: "" };
  const parts = Object.entries(s).filter(([, n]) => n > 0);
  const total = parts.reduce((a, [, n]) => a + n, 0);
  return { total, detail: parts.map(([k, n]) => `${n} ${STOP_WORDS[k] || k}`).join(", ") };
}

/** Saving and penalty of route r against the fastest, the way the server computes the eco
 * route's (saving relative to max(|E fastest|, 0.1 kWh)). */
function versusFastest(r, fastest) {
  if (!fastest || !num(r.energy_kwh) || !num(fastest.energy_kwh)) return [null, null];
  const saving = (100 * (fastest.energy_kwh - r.energy_kwh)) / Math.max(Math.abs(fastest.energy_kwh), 0.1);
  const penalty = fastest.ttt_s > 0 ? (100 * (r.ttt_s - fastest.ttt_s)) / fastest.ttt_s : null;
  return [saving, penalty];
}

function fillTable() {
  const routes = routesOf();
  const fastest = routes.find((r) => r.fastest) || null;
  const rows = routes.map((r, i) => {
    const st = stopsText(r.stops);
    const [saving, penalty] = versusFastest(r, fastest);
    const problems = routeProblems(r);
    const badges = (r.charging ? '<span class="badge charging">⚡ charging</span>' : "")
      + (r.eco ? '<span class="badge eco">eco</span>' : "")
      + (r.fastest ? '<span class="badge fastest">fastest</span>' : "");
    return `<tr data-index="${i}" class="${i === state.selected ? "selected" : ""}${problems.length ? " infeasible" : ""}">
      <td><span class="swatch" style="background:${routeColour(i)}"></span></td>
      <td>${esc(r.rank ?? i + 1)}${badges}</td>
      <td class="energy">${fmt(r.energy_kwh, 3)}</td>
      <td class="energy-full">${fmt(r.energy_full_kwh, 3)}</td>
      <td>${fmt(r.ttt_s / 60, 1)}</td>
      <td>${fmt(r.distance_m / 1000, 2)}</td>
      <td title="${esc(st.detail)}">${st.total ?? "–"}</td>
      <td>${r.fastest ? "–" : pct(saving)}</td>
      <td>${r.fastest ? "–" : pct(penalty)}</td>
      <td>${r.pareto === true ? "yes" : r.pareto === false ? "no" : "–"}</td>
      <td title="${esc(problems.join("; "))}">${driveProblems(r).length ? "⚠ no" : "yes"}</td>
      <td class="soc" title="${num(r.soc_min_pct) ? `lowest on the way ${fmt(r.soc_min_pct, 1)} %` : ""}">${num(r.soc_arrival_pct) ? `${fmt(r.soc_arrival_pct, 1)} %${r.reachable === false ? " ⚠ no" : ""}` : "–"}</td>
    </tr>`;
  });
  const tbody = $("routes").tBodies[0];
  tbody.innerHTML = rows.join("");
  for (const tr of tbody.rows) tr.addEventListener("click", () => select(Number(tr.dataset.index)));
  showNotes();
}

/** The selected route's problems in full (the table marks the others; hover shows them). */
function showNotes() {
  const routes = routesOf();
  const r = routes[state.selected];
  const others = routes.filter((x, i) => i !== state.selected && routeProblems(x).length).length;
  const lines = r ? routeProblems(r).map((m) => `<div class="warn">⚠ Route ${esc(r.rank ?? state.selected + 1)}: ${esc(m)}</div>`) : [];
  for (const [k, s] of ((r && r.charge_stops) || []).entries()) {
    const st = s.station || {};
    lines.push(`<div class="charge-stop">⚡ Stop ${k + 1} at ${fmt(s.distance_m / 1000, 1)} km: `
      + `${esc(st.name || st.id || "station")} (${esc(st.connector)}, ${fmt(st.power_kw, 0)} kW), `
      + `${fmt(s.soc_arrive_pct, 1)} → ${fmt(s.soc_depart_pct, 1)} %, ${fmt(s.charge_s / 60, 1)} min`
      + ` (${fmt(s.energy_kwh, 2)} kWh)</div>`);
  }
  if (r && num(r.trip_s) && r.charge_stops && r.charge_stops.length) {
    lines.push(`<div>Trip ${fmt(r.trip_s / 60, 1)} min: ${fmt(r.ttt_s / 60, 1)} driving, ${fmt(r.charge_s / 60, 1)} charging.</div>`);
  }
  if (others) lines.push(`<div>${others} other route${others > 1 ? "s" : ""} marked ⚠ too (select one, or hover its ⚠ cell).</div>`);
  $("route-notes").innerHTML = lines.join("");
}

function summarise(res) {
  const routes = routesOf();
  if (!routes.length) { status("The server returned no route.", "error"); return; }
  const eco = routes.find((r) => r.eco) || routes[0];
  const fastest = routes.find((r) => r.fastest);
  let text = `${routes.length} route${routes.length > 1 ? "s" : ""} in ${esc(res.region || state.region.name)}. `;
  const ref = res.fastest || null;  // the reference fastest route, returned or not
  if (fastest && fastest !== eco && num(res.eco_saving_pct)) {
    text += `The eco route (${esc(eco.rank)}) saves <b>${pct(res.eco_saving_pct)}</b> battery energy `
      + `against the fastest (${esc(fastest.rank)}) for <b>${pct(res.time_penalty_pct)}</b> more time.`;
  } else if (!fastest && ref && num(res.eco_saving_pct) && res.eco_fastest_edges_apart > 0) {
    text += `The eco route saves <b>${pct(res.eco_saving_pct)}</b> battery energy against the fastest `
      + `route (not shown: ${fmt(ref.ttt_s / 60, 1)} min, ${fmt(ref.energy_kwh, 3)} kWh) for `
      + `<b>${pct(res.time_penalty_pct)}</b> more time.`;
  } else {
    text += "The least-energy route is also the fastest.";
  }
  const apart = res.eco_fastest_edges_apart;
  if (num(apart) && apart > 0 && (apart <= 2 || res.eco_fastest_shared_pct >= 95)) {
    text += ` The eco and the fastest are nearly one route: ${apart} road edge${apart > 1 ? "s" : ""} `
      + `apart, ${pct(res.eco_fastest_shared_pct)} of the length shared.`;
  }
  if (res.omitted && res.omitted.reason) {
    text += ` <br>${esc(res.omitted.returned)} of the ${esc(res.omitted.requested)} routes asked for: `
      + `${esc(res.omitted.reason)}.`;
  }
  const bad = routes.filter((r) => driveProblems(r).length).length;
  if (bad) text += ` <br>⚠ ${bad} of them cannot be driven as planned by this vehicle (dashed; see the table).`;
  const short = routes.filter((r) => r.reachable === false).length;
  if (short) {
    text += ` <br>⚠ ${short === routes.length ? "None" : `${routes.length - short}`} of them `
      + `${routes.length - short > 1 ? "keep" : "keeps"} the battery above the reserve all the way (see the table).`;
  }
  status(text, bad || short ? "warn" : "");
}

function showSnaps(snap) {
  snapLayer.clearLayers();
  const lines = [];
  for (const [which, letter] of [["origin", "A"], ["destination", "B"]]) {
    const s = snap && snap[which];
    const typed = state[which];
    if (!s || !num(s.lat) || !num(s.lon)) continue;
    const far = s.distance_m > 100;
    L.polyline([typed, [s.lat, s.lon]], { pane: "snap", color: far ? "#c0392b" : "#555", weight: 2,
      dashArray: "4 4", interactive: false }).addTo(snapLayer);
    const dot = L.circleMarker([s.lat, s.lon], { pane: "snap", radius: 5, color: "#222", weight: 2,
      fillColor: "#fff", fillOpacity: 1, className: `snap-point snap-${which}` }).addTo(snapLayer);
    if (s.distance_m >= 20) {
      dot.bindTooltip(`${letter} snapped ${fmt(s.distance_m, 0)} m to the road`, {
        permanent: true, direction: "right", offset: [6, 0], className: `snap-tip${far ? " far" : ""}` });
    }
    const edge = s.edge ? ` (road OSM ${s.edge.u} → ${s.edge.v})` : "";
    lines.push(`<div class="snap${far ? " far" : ""}"><span class="pin pin-${letter.toLowerCase()}">${letter}</span>
      ${which} snapped <b>${fmt(s.distance_m, 0)} m</b> onto the nearest drivable road${edge}${far ? ": the route starts or ends there, not at the point clicked" : ""}.</div>`);
  }
  $("snaps").innerHTML = lines.join("");
}

function select(i) {
  if (!routesOf()[i]) return;
  state.selected = i;
  drawRoutes();
  for (const tr of $("routes").tBodies[0].rows) tr.classList.toggle("selected", Number(tr.dataset.index) === i);
  showNotes();
  drawCharts();
}

/* ------------------------------------------------------------------ charts */

const hoverMarker = L.circleMarker([0, 0], { pane: "snap", radius: 7, color: "#000", weight: 2,
  fillColor: "#ffeb3b", fillOpacity: 1, interactive: false, className: "hover-marker" });
state.hoverMarker = hoverMarker;
hoverMarker.bindTooltip("", { permanent: true, direction: "top", offset: [0, -8], className: "hover-tip" });

function destroyCharts() {
  for (const c of state.charts) c.destroy();
  state.charts = [];
  for (const id of ["chart-speed", "chart-elev", "chart-energy", "chart-soc"]) $(id).innerHTML = "";
  $("chart-soc").hidden = true;
}

function selectedProfile() {
  const p = state.profiles && state.profiles[state.selected];
  const r = routesOf()[state.selected];
  // The profiles come from a second request: use them only if they are this route's.
  if (!p || !r || !Array.isArray(p.x_m) || !p.x_m.length) return null;
  if (num(r.distance_m) && Math.abs(p.x_m[p.x_m.length - 1] - r.distance_m) > 1) return null;
  return p;
}

function drawCharts() {
  destroyCharts();
  const r = routesOf()[state.selected];
  if (!r) return;
  const p = selectedProfile();
  if (!p) {
    const why = state.profilesError ? `profiles unavailable: ${state.profilesError.message}`
      : state.profiles ? "the profiles do not match this route; route again" : "loading profiles…";
    $("charts-title").textContent = `Route ${r.rank ?? state.selected + 1}: ${why}`;
    return;
  }
  const colour = routeColour(state.selected);
  let title = `Route ${r.rank ?? state.selected + 1} profile against distance (hover to see the place on the map)`;
  if (p.signal_case === "red" || p.signal_case === "green") {
    if (p.case_weight < 1) {
      title += ` · shown: the all-${p.signal_case} signal case (probability ${fmt(p.case_weight * 100, 0)} %); `
        + "the table's energies are the mean over both cases";
    }
  }
  $("charts-title").textContent = title;
  const km = p.x_m.map((x) => x / 1000);
  const withSoc = Array.isArray(p.soc_pct) && p.soc_pct.length === p.x_m.length;
  $("chart-soc").hidden = !withSoc;
  const nCharts = withSoc ? 4 : 3;
  const width = Math.max(200, Math.floor(($("charts").clientWidth - 6 * nCharts) / nCharts));
  const base = (yLabel) => ({
    width, height: 175,
    cursor: { sync: { key: "ecoroute-profile" }, drag: { x: false, y: false }, points: { size: 6 } },
    scales: { x: { time: false } },
    axes: [{ label: "distance, km", size: 34, labelSize: 14 }, { label: yLabel, size: 46, labelSize: 14 }],
    legend: { live: true },
    hooks: { setCursor: [(u) => hoverAt(u.cursor.idx)] },
  });
  const regionHasElevation = state.region && state.region.has_elevation !== false;
  const speed = new uPlot({
    ...base("km/h"),
    series: [{ label: "km", value: (u, v) => fmt(v, 2) },
      { label: "speed", stroke: colour, width: 2, value: (u, v) => fmt(v, 0) },
      { label: "speed limit", stroke: "#666", width: 1.5, dash: [6, 4],
        paths: uPlot.paths.stepped({ align: 1 }), value: (u, v) => fmt(v, 0) }],
  }, [km, p.speed_kph, p.limit_kph], $("chart-speed"));
  const elev = new uPlot({
    ...base(regionHasElevation ? "elevation, m" : "elevation (no DEM)"),
    series: [{ label: "km", value: (u, v) => fmt(v, 2) },
      { label: "elevation", stroke: "#8c510a", width: 2, fill: "rgba(140,81,10,0.12)",
        value: (u, v) => `${fmt(v, 0)} m` }],
  }, [km, p.elevation_m], $("chart-elev"));
  const energy = new uPlot({
    ...base("kWh since start"),
    series: [{ label: "km", value: (u, v) => fmt(v, 2) },
      { label: "predicted", stroke: colour, width: 2, value: (u, v) => fmt(v, 3) },
      { label: "full model", stroke: "#333", width: 1.5, dash: [5, 3], value: (u, v) => fmt(v, 3) }],
  }, [km, p.energy_kwh, p.energy_full_kwh], $("chart-energy"));
  state.charts = [speed, elev, energy];
  if (withSoc) {
    const reserve = num(p.soc_reserve_pct) ? p.soc_reserve_pct : null;
    state.charts.push(new uPlot({
      ...base("state of charge, %"),
      series: [{ label: "km", value: (u, v) => fmt(v, 2) },
        { label: "charge", stroke: "#1a9850", width: 2, value: (u, v) => `${fmt(v, 1)} %` },
        { label: "reserve", stroke: "#d73027", width: 1.5, dash: [6, 4], value: (u, v) => `${fmt(v, 0)} %` }],
    }, [km, p.soc_pct, p.x_m.map(() => reserve)], $("chart-soc")));
  }
}

function hoverAt(idx) {
  const p = selectedProfile();
  if (!p || idx == null || idx < 0 || idx >= p.lat.length) { hoverMarker.remove(); return; }
  hoverMarker.setLatLng([p.lat[idx], p.lon[idx]]);
  if (!map.hasLayer(hoverMarker)) hoverMarker.addTo(map);
  hoverMarker.setTooltipContent(`${fmt(p.x_m[idx] / 1000, 2)} km · ${fmt(p.speed_kph[idx], 0)} km/h · `
    + `${fmt(p.energy_kwh[idx], 3)} kWh`);
  hoverMarker.idx = idx;
}

/** Hovering the selected route on the map moves the charts' cursor to the nearest sample. */
function hoverFromMap(latlng) {
  const p = selectedProfile();
  if (!p || !state.charts.length) return;
  let best = 0, bestD = Infinity;
  const k = Math.cos(latlng.lat * Math.PI / 180);
  for (let i = 0; i < p.lat.length; i++) {
    const d = (p.lat[i] - latlng.lat) ** 2 + ((p.lon[i] - latlng.lng) * k) ** 2;
    if (d < bestD) { bestD = d; best = i; }
  }
  const u = state.charts[0];
  u.setCursor({ left: u.valToPos(p.x_m[best] / 1000, "x"), top: 10 });
}

/* ------------------------------------------------------------------ setup */

function updateControls() {
  const a = Number($("accel").value);
  const word = a < 1.5 ? "gentle" : a < 3.0 ? "moderate" : a < 4.5 ? "brisk" : "aggressive";
  $("accel-out").textContent = `${a.toFixed(1)} m/s² (${word})`;
  $("pred-row").style.display = $("signals").value === "expected" ? "" : "none";
}

function shareLink() {
  const q = new URLSearchParams({ region: state.region.name, vehicle: $("vehicle").value,
    accel: $("accel").value, signals: $("signals").value, k: $("k").value });
  if ($("signals").value === "expected") q.set("p_red", $("p_red").value);
  if ($("soc").value !== "") { q.set("soc", $("soc").value); q.set("reserve", $("reserve").value); }
  if ($("soc").value !== "" && $("charging").checked) q.set("charging", "plan");
  if (state.origin) q.set("o", state.origin.map((x) => x.toFixed(6)).join(","));
  if (state.destination) q.set("d", state.destination.map((x) => x.toFixed(6)).join(","));
  history.replaceState(null, "", `${location.pathname}?${q}`);
}

async function loadRegion(fit) {
  const r = state.regions.find((x) => x.name === $("region").value);
  state.region = r;
  inspectLayer.clearLayers(); $("inspector").innerHTML = "";
  if (fit) {
    const [w, s, e, n] = r.bbox;
    map.fitBounds([[s, w], [n, e]], { padding: [10, 10] });
  }
  status(`Loading ${esc(r.name)}…`, "busy");
  const baseP = api("GET", `/basemap?region=${encodeURIComponent(r.name)}`)
    .then((fc) => { if (state.region === r) drawBasemap(fc); })
    .catch((e) => {
      regionBase.clearLayers(); labelLines = []; baseLayers = null; state.basemapFeatures = 0;
      status(`No basemap for ${esc(r.name)} (${esc(e.message)}); showing the routing graph only.`, "error");
    });
  await Promise.all([baseP, loadEdges()]);
  if (!state.result && $("status").className !== "error") {
    status(`${esc(r.name)}: ${r.nodes} nodes, ${r.edges} road edges${r.has_elevation === false ? ", no elevation data" : ""}. `
      + "Click the map to set the origin, then the destination.");
  }
}

function onDrivingChange() {
  updateControls();
  loadEdges();
  if (state.origin && state.destination) route();
}

async function init() {
  updateControls();
  let regions, vehicles;
  try {
    [regions, vehicles] = await Promise.all([api("GET", "/regions"), api("GET", "/vehicles")]);
  } catch (e) { showError("Cannot start", e); return; }
  state.regions = regions;
  state.vehicles = vehicles.vehicles || [];
  $("vehicle").innerHTML = state.vehicles.map((v) =>
    `<option value="${esc(v.name)}">${esc(v.name)}${v.description ? ` — ${esc(v.description)}` : ""}</option>`).join("");
  if (state.vehicles.some((v) => v.name === "leaf-2013")) $("vehicle").value = "leaf-2013";
  if (!regions.length) { status("No region is loaded: start the server with --region NAME.", "error"); return; }
  $("region").innerHTML = regions.map((r) => `<option>${esc(r.name)}</option>`).join("");

  // Shareable links: /map?region=andorra&o=lat,lon&d=lat,lon[&vehicle=&accel=&signals=&p_red=&k=&soc=&reserve=]
  const params = new URLSearchParams(location.search);
  if (params.get("region") && regions.some((r) => r.name === params.get("region"))) $("region").value = params.get("region");
  if (params.get("vehicle") && state.vehicles.some((v) => v.name === params.get("vehicle"))) $("vehicle").value = params.get("vehicle");
  for (const [param, id] of [["accel", "accel"], ["signals", "signals"], ["p_red", "p_red"], ["k", "k"],
    ["soc", "soc"], ["reserve", "reserve"]]) {
    if (params.get(param)) $(id).value = params.get(param);
  }
  if (params.get("charging") === "plan") $("charging").checked = true;
  updateControls();
  await loadRegion(true);
  state.ready = true;

  $("region").addEventListener("change", () => { clearRoutes(); setPoint("origin", null); setPoint("destination", null); loadRegion(true); });
  for (const id of ["vehicle", "accel", "signals", "p_red", "soc", "reserve", "charging"]) $(id).addEventListener("change", onDrivingChange);
  $("accel").addEventListener("input", updateControls);
  $("k").addEventListener("change", () => route());
  $("form").addEventListener("submit", (ev) => { ev.preventDefault(); if (readTypedPoints()) route(); });
  for (const id of ["origin", "destination"]) {
    $(id).addEventListener("change", () => { const p = parseLatLon($(id).value); if (!p.error) setPoint(id, p.value); });
  }
  $("swap").addEventListener("click", () => {
    const o = state.origin, d = state.destination;
    setPoint("origin", d); setPoint("destination", o);
    route();
  });
  $("clear").addEventListener("click", () => {
    clearRoutes(); setPoint("origin", null); setPoint("destination", null);
    inspectLayer.clearLayers(); $("inspector").innerHTML = ""; map.closePopup();
    status("Cleared. Click the map to set the origin.");
  });
  for (const radio of document.querySelectorAll("input[name=mode]")) {
    radio.addEventListener("change", () => {
      state.mode = radio.value;
      $("map").classList.toggle("inspect", state.mode === "inspect");
      if (state.mode === "inspect" && !map.hasLayer(energyLayer)) energyLayer.addTo(map);
      status(state.mode === "inspect" ? "Click a coloured road to see its energy, time, grade and turns."
        : "Click the map to set the origin, then the destination.");
    });
  }
  const o = params.get("o") && parseLatLon(params.get("o"));
  const d = params.get("d") && parseLatLon(params.get("d"));
  if (o && d && o.value && d.value) {
    setPoint("origin", o.value); setPoint("destination", d.value);
    route();
  }
}

init();

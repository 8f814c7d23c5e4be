/* /map/lrm: ecoroute's routes in Leaflet Routing Machine (LRM 3.2.12, vendored), a
 * third-party OSRM client, pointed at this service's OSRM v5 route service.
 *
 * LRM's own OSRM v1 router calls GET /route/v1/{profile}/{lon,lat;lon,lat}?overview=false
 * &alternatives=true&steps=true&hints=... exactly as it calls OSRM, and its bundled
 * osrm-text-instructions turns our steps into the itinerary's sentences. The one
 * addition: a subclass keeps each route's energy (OSRM has none), for the summaries.
 *
 * Query parameters: o=lat,lon and d=lat,lon (default: the README's trip, Sant Julià de
 * Lòria to Encamp), vehicle (the profile; default "driving", the default vehicle), and
 * our options, passed through to /route/v1: max_accel, signals, p_red, soc_start_pct,
 * soc_reserve_pct, payload_kg, ambient_c, vehicle_limits, region.
 */
"use strict";

const { params, DEFAULT_ORIGIN, DEFAULT_DESTINATION, FILL, ROAD, esc, fmt, latLonParam,
        ourOptions, regionBasemap } = window.ecorouteOsrm;  // static/osrm_pages.js
const OSM_TILES = "https://tile.openstreetmap.org/{z}/{x}/{y}.png";

/** What the page shows; on window for the browser test and the console. */
const lrm = { ready: false, routes: null, selected: null, error: null, basemapFeatures: 0 };
window.lrm = lrm;

/* ------------------------------------------------------------------ map */

const map = L.map("map", { zoomSnap: 0.5, minZoom: 7, maxZoom: 19 });
lrm.map = map;
map.attributionControl.setPrefix('<a href="https://leafletjs.com">Leaflet</a> · '
  + '<a href="https://www.liedman.net/leaflet-routing-machine/">Leaflet Routing Machine</a>');
map.attributionControl.addAttribution("map data © OpenStreetMap contributors (ODbL)");
map.createPane("basemap").style.zIndex = 250;

// The region drawn from its own OSM extract (GET /basemap), plainly; OpenStreetMap's
// tiles only if chosen in the layer switcher (they need the internet).
const regionBase = L.layerGroup().addTo(map);
const osmTiles = L.tileLayer(OSM_TILES, { maxZoom: 19, attribution: "© OpenStreetMap contributors" });
L.control.layers({ "Region map (from its OSM extract)": regionBase,
                   "OpenStreetMap tiles (needs internet)": osmTiles },
                 {}, { position: "bottomright" }).addTo(map);
L.control.scale({ metric: true, imperial: false }).addTo(map);

function drawBasemap(fc) {
  const renderer = L.canvas({ pane: "basemap", padding: 0.4 });
  const of = (layer, keep = () => true) => ({ type: "FeatureCollection",
    features: fc.features.filter((f) => f.properties.layer === layer && keep(f)) });
  const style = (s) => ({ renderer, interactive: false, style: s });
  regionBase.addLayer(L.geoJSON(of("landuse"), style((f) => ({
    stroke: false, fillOpacity: 1, fillColor: FILL[f.properties.class] || "#e8e8e8" }))));
  regionBase.addLayer(L.geoJSON(of("water"), style(() => ({
    stroke: false, fillColor: "#aad3df", fillOpacity: 1 }))));
  regionBase.addLayer(L.geoJSON(of("waterway"), style(() => ({ color: "#8cc4d6", weight: 1.5 }))));
  const roads = of("road", (f) => ROAD[f.properties.class]);
  regionBase.addLayer(L.geoJSON(roads, style((f) => ({
    color: "#999", weight: ROAD[f.properties.class][1] + 1.5 }))));
  regionBase.addLayer(L.geoJSON(roads, style((f) => ({
    color: ROAD[f.properties.class][0], weight: ROAD[f.properties.class][1] }))));
  for (const f of of("place", (p) => ["town", "city"].includes(p.properties.class)).features) {
    const [lon, lat] = f.geometry.coordinates;
    L.marker([lat, lon], { pane: "basemap", interactive: false, keyboard: false,
      icon: L.divIcon({ className: "place-label", iconSize: null, html: esc(f.properties.name) }),
    }).addTo(regionBase);
  }
}

/* --------------------------------------------------------------- routing */

/** LRM's OSRM v1 router, also keeping each route's energy and flags (OSRM has none). */
const EnergyOSRMv1 = L.Routing.OSRMv1.extend({
  _convertRoute(responseRoute) {
    const route = L.Routing.OSRMv1.prototype._convertRoute.call(this, responseRoute);
    route.energy = {
      kwh: responseRoute.energy_kwh, fullKwh: responseRoute.energy_full_kwh,
      weight: responseRoute.weight, weightName: responseRoute.weight_name,
      eco: responseRoute.eco, fastest: responseRoute.fastest, feasible: responseRoute.feasible,
      socArrivalPct: responseRoute.soc_arrival_pct,
    };
    return route;
  },
  // LRM asks again with overview=full on zooming in to a simplified line; its lines are
  // made of our steps' geometries, which are the route's full geometry already.
  requiresMoreDetail() { return false; },
});

const profile = params.get("vehicle") || "driving";
const ours = ourOptions();

const router = new EnergyOSRMv1({
  serviceUrl: `${location.origin}/route/v1`, profile,
  requestParameters: Object.keys(ours).length ? ours : undefined,
});
const origin = latLonParam("o", DEFAULT_ORIGIN);
const destination = latLonParam("d", DEFAULT_DESTINATION);

const routeWord = (r) => `Route ${r.routesIndex + 1}${r.energy && r.energy.eco ? " (eco)" : ""}`
  + `${r.energy && r.energy.fastest ? " (fastest)" : ""}`;

/** The routes and both points in view, clear of the itinerary on the right. */
function fit(routes) {
  const b = L.latLngBounds([origin, destination]);
  for (const r of routes) for (const ll of r.coordinates) b.extend(ll);
  const panel = document.querySelector(".leaflet-routing-container");
  const right = panel ? panel.offsetWidth + 30 : 30;
  const bottom = caption.div ? caption.div.offsetHeight + 30 : 30;
  map.fitBounds(b, { paddingTopLeft: [30, 30], paddingBottomRight: [right, bottom], maxZoom: 16 });
}

const control = L.Routing.control({
  router,
  waypoints: [L.latLng(origin), L.latLng(destination)],
  showAlternatives: true,
  fitSelectedRoutes: false,  // fitted below, clear of the itinerary
  collapsible: false,
  // LRM's own line; kept so that the test can read what is drawn.
  routeLine: (route, options) => {
    const line = L.Routing.line(route, options);
    if (!options.isAlternative) lrm.line = line;
    return line;
  },
  lineOptions: { styles: [{ color: "#fff", opacity: 0.9, weight: 9 },
                          { color: "#1a7f45", opacity: 1, weight: 5, className: "lrm-route" }] },
  altLineOptions: { styles: [{ color: "#fff", opacity: 0.8, weight: 7 },
                             { color: "#7570b3", opacity: 0.9, weight: 3.5, className: "lrm-alt" }] },
  // LRM's summary with our energy: the template gets the route (`energy` from the router).
  summaryTemplate: (d) => `<h2>${esc(routeWord(d))}${d.name ? `: ${esc(d.name)}` : ""}</h2>`
    + `<h3>${esc(d.distance)}, ${esc(d.time)}, `
    + `<span class="energy">${fmt(d.energy && d.energy.kwh, 3)} kWh</span></h3>`,
}).addTo(map);
lrm.control = control;

/* ------------------------------------------------------------- caption */

const caption = L.control({ position: "bottomleft" });
caption.onAdd = function () {
  this.div = L.DomUtil.create("div", "caption");
  this.div.id = "caption";
  L.DomEvent.disableClickPropagation(this.div);
  return this.div;
};
caption.addTo(map);

function showCaption(body) {
  const back = new URLSearchParams({ o: origin.join(","), d: destination.join(",") });
  if (profile !== "driving") back.set("vehicle", profile);
  caption.div.innerHTML = `<h1>ecoroute in Leaflet Routing Machine</h1>${body}
    <footer>LRM's OSRM router on <code>/route/v1/${esc(profile)}</code>; routes ranked by battery
    energy (<code>weight</code>, kWh). <a href="/map?${back}">The map page</a> ·
    <a href="/static/vendor/VERSIONS.json">libraries</a></footer>`;
}

function describe(routes, selected) {
  const items = routes.map((r) => `<li class="${r === selected ? "selected" : ""}">`
    + `${esc(routeWord(r))}: <b>${fmt(r.energy.kwh, 3)} kWh</b>, `
    + `${fmt(r.summary.totalTime / 60, 1)} min, ${fmt(r.summary.totalDistance / 1000, 2)} km`
    + `${typeof r.energy.socArrivalPct === "number" ? `, ${fmt(r.energy.socArrivalPct, 1)} % on arrival` : ""}`
    + "</li>").join("");
  return `${routes.length} route${routes.length > 1 ? "s" : ""} for ${esc(profile)}:<ul>${items}</ul>`;
}

const plain = (r) => ({
  index: r.routesIndex, coordinates: r.coordinates.map((ll) => [ll.lat, ll.lng]),
  instructions: r.instructions.map((i) => i.text), summary: r.summary, energy: r.energy,
});

let fitPending = false;
control.on("routingstart", () => { lrm.ready = false; showCaption("Routing…"); });  // a waypoint moved
control.on("routesfound", (e) => {
  lrm.routes = e.routes.map(plain);
  lrm.error = null;
  fitPending = true;  // once the caption says what was found
});
control.on("routeselected", (e) => {
  lrm.selected = plain(e.route);
  const all = [e.route, ...e.alternatives].sort((a, b) => a.routesIndex - b.routesIndex);
  showCaption(describe(all, e.route));
  if (fitPending) fit(all);
  fitPending = false;
  lrm.ready = true;
});
control.on("routingerror", async (e) => {
  // LRM says only "HTTP request failed"; the service's own message says why.
  let message = (e.error && e.error.message) || "routing failed";
  if (e.error && e.error.url) {
    try {
      const answer = await (await fetch(e.error.url)).json();
      if (answer && answer.message) message = `${answer.code}: ${answer.message}`;
    } catch (err) { /* keep LRM's words */ }
  }
  lrm.error = message;
  showCaption(`<div class="error">No route: ${esc(message)}</div>`);
  lrm.ready = true;
});

/* ---------------------------------------------------------------- start */

async function init() {
  showCaption("Routing…");
  map.fitBounds(L.latLngBounds([origin, destination]), { padding: [40, 40] });
  let fc = null;
  try {
    fc = await regionBasemap(origin);
  } catch (e) { return; }  // the route still comes; only the region map is missing
  if (!fc) return;
  drawBasemap(fc);
  lrm.basemapFeatures = fc.features.length;
}

init();

/* /map/maplibre: ecoroute's routes in MapLibre GL Directions (0.9.1, vendored), a
 * third-party OSRM client, on a MapLibre GL JS map (5.24.2, vendored; WebGL).
 *
 * The plugin calls GET /route/v1/{profile}/{lon,lat;lon,lat}?{requestOptions} as it calls
 * OSRM, decodes each route's geometry and draws it (alternatives too) in its own GeoJSON
 * source. The map's style uses only our data: the region drawn from GET /basemap as
 * GeoJSON (fills, lines and circles, no text: labels would need glyphs from elsewhere).
 * The one addition: a subclass keeps the answer (energy per route, OSRM has none) and the
 * service's error message, which the plugin would drop.
 *
 * Query parameters: o=lat,lon and d=lat,lon (default: the README's trip, Sant Julià de
 * Lòria to Encamp), vehicle (the profile; default "driving", the default vehicle), and
 * our options, passed through to /route/v1: max_accel, signals, p_red, soc_start_pct,
 * soc_reserve_pct, payload_kg, ambient_c, vehicle_limits, region.
 */
import MapLibreGlDirections from "/static/vendor/maplibre-gl-directions.js";

const { DEFAULT_ORIGIN, DEFAULT_DESTINATION, FILL, ROAD, esc, fmt, latLonParam, ourOptions,
        params, regionBasemap } = window.ecorouteOsrm;  // static/osrm_pages.js

/** What the page shows; on window for the browser test and the console. */
const mlx = { ready: false, answer: null, url: null, error: null, basemapFeatures: 0 };
window.mlx = mlx;

const origin = latLonParam("o", DEFAULT_ORIGIN);
const destination = latLonParam("d", DEFAULT_DESTINATION);
const profile = params.get("vehicle") || "driving";
const ours = ourOptions();

/* ------------------------------------------------------------------ map */

const byClass = (table, at, fallback) => ["match", ["get", "class"],
  ...Object.entries(table).flatMap(([k, v]) => [k, at === null ? v : v[at]]), fallback];
const isLayer = (name) => ["==", ["get", "layer"], name];
const roads = ["all", isLayer("road"), ["in", ["get", "class"], ["literal", Object.keys(ROAD)]]];

// The region from its own OSM extract, drawn as map.js and lrm.js draw it; no text.
const style = {
  version: 8,
  sources: { basemap: { type: "geojson", data: { type: "FeatureCollection", features: [] },
                        attribution: "map data © OpenStreetMap contributors (ODbL)" } },
  layers: [
    { id: "background", type: "background", paint: { "background-color": "#f2efe9" } },
    { id: "landuse", type: "fill", source: "basemap", filter: isLayer("landuse"),
      paint: { "fill-color": byClass(FILL, null, "#e8e8e8") } },
    { id: "water", type: "fill", source: "basemap", filter: isLayer("water"),
      paint: { "fill-color": "#aad3df" } },
    { id: "waterway", type: "line", source: "basemap", filter: isLayer("waterway"),
      paint: { "line-color": "#8cc4d6", "line-width": 1.5 } },
    { id: "road-casing", type: "line", source: "basemap", filter: roads,
      layout: { "line-join": "round", "line-cap": "round" },
      paint: { "line-color": "#999", "line-width": ["+", byClass(ROAD, 1, 1), 1.5] } },
    { id: "road", type: "line", source: "basemap", filter: roads,
      layout: { "line-join": "round", "line-cap": "round" },
      paint: { "line-color": byClass(ROAD, 0, "#fff"), "line-width": byClass(ROAD, 1, 1) } },
    { id: "place", type: "circle", source: "basemap",
      filter: ["all", isLayer("place"), ["in", ["get", "class"], ["literal", ["town", "city"]]]],
      paint: { "circle-radius": 4, "circle-color": "#333", "circle-stroke-color": "#fff",
               "circle-stroke-width": 1.5 } },
  ],
};

const map = new maplibregl.Map({
  container: "map", style, attributionControl: false,
  bounds: [[Math.min(origin[1], destination[1]), Math.min(origin[0], destination[0])],
           [Math.max(origin[1], destination[1]), Math.max(origin[0], destination[0])]],
  fitBoundsOptions: { padding: 60 },
});
mlx.map = map;
map.addControl(new maplibregl.AttributionControl({ compact: false, customAttribution:
  '<a href="https://maplibre.org/">MapLibre</a> · '
  + '<a href="https://github.com/maplibre/maplibre-gl-directions">MapLibre GL Directions</a>' }));
map.addControl(new maplibregl.NavigationControl({ showCompass: false }), "top-right");
map.addControl(new maplibregl.ScaleControl({ unit: "metric" }), "bottom-right");

/* --------------------------------------------------------------- routing */

/** The plugin, also keeping the whole answer (energy per route) and the service's own
 * error message (the plugin's setWaypoints swallows a failed request). */
class EnergyDirections extends MapLibreGlDirections {
  async fetch(request) {
    mlx.url = `${request.url}?${request.payload}`;
    try {
      const answer = await super.fetch(request);
      mlx.answer = answer;
      mlx.error = null;
      return answer;
    } catch (err) {
      mlx.answer = null;
      mlx.error = err.message;
      throw err;
    }
  }
}

const routeWord = (r, i) => `Route ${i + 1}${r.eco ? " (eco)" : ""}${r.fastest ? " (fastest)" : ""}`;

function showCaption(body) {
  const back = new URLSearchParams({ o: origin.join(","), d: destination.join(",") });
  if (profile !== "driving") back.set("vehicle", profile);
  document.getElementById("caption").innerHTML = `<h1>ecoroute in MapLibre GL Directions</h1>
    ${body}<footer>The plugin on <code>/route/v1/${esc(profile)}</code>; routes ranked by
    battery energy (<code>weight</code>, kWh); click a purple alternative to select it.
    <a href="/map?${back}">The map page</a> · <a href="/map/lrm?${back}">LRM</a> ·
    <a href="/static/vendor/VERSIONS.json">libraries</a></footer>`;
}

function describe(answer, selected) {
  const items = answer.routes.map((r, i) => `<li class="${i === selected ? "selected" : ""}">`
    + `${esc(routeWord(r, i))}: <b>${fmt(r.energy_kwh, 3)} kWh</b>, `
    + `${fmt(r.duration / 60, 1)} min, ${fmt(r.distance / 1000, 2)} km`
    + `${typeof r.soc_arrival_pct === "number" ? `, ${fmt(r.soc_arrival_pct, 1)} % on arrival` : ""}`
    + "</li>").join("");
  const n = answer.routes.length;
  return `${n} route${n > 1 ? "s" : ""} for ${esc(profile)}:<ul>${items}</ul>`;
}

/** Every route drawn in view, clear of the caption. */
function fit() {
  const b = new maplibregl.LngLatBounds();
  for (const line of directions.routelines.flat()) {
    for (const p of line.geometry.coordinates) b.extend(p);
  }
  const bottom = document.getElementById("caption").offsetHeight + 50;
  if (!b.isEmpty()) map.fitBounds(b, { padding: { top: 40, left: 40, right: 60, bottom } });
}

let directions;

async function route() {
  mlx.ready = false;
  showCaption("Routing…");
  await directions.setWaypoints([[origin[1], origin[0]], [destination[1], destination[0]]]);
  describeSelection();  // the caption's final height, for the fit
  fit();
  settled();
}

/** The caption for the plugin's current answer and selected route. */
function describeSelection() {
  mlx.selected = directions.selectedRouteIndex;
  if (mlx.answer) showCaption(describe(mlx.answer, directions.selectedRouteIndex));
  else showCaption(`<div class="error">No route: ${esc(mlx.error || "routing failed")}</div>`);
}

/** After every request (the first, and each one a dragged or added waypoint makes). */
function settled() {
  describeSelection();
  mlx.ready = true;
}

/* ---------------------------------------------------------------- start */

async function drawBasemap() {
  const fc = await regionBasemap(origin);
  if (!fc) return;
  map.getSource("basemap").setData(fc);
  mlx.basemapFeatures = fc.features.length;
}

map.on("load", () => {
  directions = new EnergyDirections(map, {
    api: `${location.origin}/route/v1`, profile,
    // Full geometry at 1e-6°; OSRM's defaults would be a simplified overview at 1e-5°.
    requestOptions: { alternatives: "true", overview: "full", geometries: "polyline6", ...ours },
  });
  directions.interactive = true;  // drag a waypoint, click to add one, pick an alternative
  directions.on("fetchroutesstart", () => { mlx.ready = false; showCaption("Routing…"); });
  directions.on("fetchroutesend", () => setTimeout(settled));  // once the plugin has drawn
  map.on("click", () => { if (mlx.ready) describeSelection(); });  // an alternative picked
  mlx.directions = directions;
  route();
  drawBasemap().catch(() => {});  // the route still comes; only the region map is missing
});
map.on("error", (e) => console.error(`map: ${e.error && e.error.message}`));

/* What the OSRM front-end pages (/map/lrm, /map/maplibre) and the map page's downloads
 * share: our options that GET /route/v1 takes as extra query parameters (osrm.py's
 * OURS), the default trip, the basemap's colours, and small helpers. A classic script,
 * loaded before each page's own: it sets window.ecorouteOsrm.
 */
"use strict";
window.ecorouteOsrm = (() => {
  const params = new URLSearchParams(location.search);
  const OSRM_OPTIONS = ["region", "max_accel", "signals", "p_red", "soc_start_pct",
                        "soc_reserve_pct", "payload_kg", "ambient_c", "vehicle_limits"];

  /** A lat,lon query parameter, or the fallback when absent or not two numbers. */
  function latLonParam(name, fallback) {
    const parts = (params.get(name) || "").split(",").map(Number);
    return parts.length === 2 && parts.every(Number.isFinite) ? parts : fallback;
  }

  /** Our options given in the page's own query, to pass through to /route/v1. */
  function ourOptions() {
    const ours = {};
    for (const key of OSRM_OPTIONS) if (params.get(key) !== null) ours[key] = params.get(key);
    return ours;
  }

  /** The /basemap GeoJSON of the region the point [lat, lon] lies in (the page's
   * ?region= if given, else the first whose box holds it, else the first loaded), or null. */
  async function regionBasemap([lat, lon]) {
    const regions = await (await fetch("/regions")).json();
    const inside = (r) => r.bbox[0] <= lon && lon <= r.bbox[2]
      && r.bbox[1] <= lat && lat <= r.bbox[3];
    const region = regions.find((r) => r.name === params.get("region")) || regions.find(inside)
      || regions[0];
    if (!region) return null;
    const resp = await fetch(`/basemap?region=${encodeURIComponent(region.name)}`);
    return resp.ok ? resp.json() : null;
  }

  return {
    params,
    regionBasemap,
    OSRM_OPTIONS,
    DEFAULT_ORIGIN: [42.4636, 1.4913],       // Sant Julià de Lòria (README)
    DEFAULT_DESTINATION: [42.5440, 1.5960],  // Encamp's hillside (README)
    FILL: { forest: "#add19e", residential: "#e0dfdf", commercial: "#f2dad9",
            industrial: "#ebdbe8", farmland: "#eef0d5", grass: "#cdebb0", park: "#c8facc",
            rock: "#e8e0d8", wetland: "#d6e5c8" },
    ROAD: { motorway: ["#e892a2", 4], trunk: ["#f9b29c", 4], primary: ["#fcd6a4", 3.5],
            secondary: ["#f7fabf", 3], tertiary: ["#ffffff", 2.5], minor: ["#ffffff", 2],
            service: ["#ffffff", 1.2] },
    esc: (s) => String(s).replace(/[&<>"']/g, (c) => (
      { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c])),
    fmt: (x, digits) => (typeof x === "number" && Number.isFinite(x) ? x.toFixed(digits) : "–"),
    latLonParam,
    ourOptions,
  };
})();

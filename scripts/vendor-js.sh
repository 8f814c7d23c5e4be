#!/usr/bin/env bash
# Vendor the map pages' front-end libraries from the npm registry into the package.
#
#   scripts/vendor-js.sh          # install web/package-lock.json's exact versions, copy them
#   scripts/vendor-js.sh --check  # the same into a temp folder; fail if app/api/static/vendor differs
#
# web/package.json pins each library's exact version; web/package-lock.json records its
# integrity hash; `npm ci` installs exactly those (never a newer release). The built
# files, each package's LICENSE and VERSIONS.json (name, version, licence, integrity)
# go to app/api/static/vendor/, which is committed: the server needs no npm and the
# page loads nothing from a CDN. To upgrade: edit web/package.json, run
# `npm install --prefix web`, then this script, and commit the lock and vendor/ together.
set -euo pipefail
cd "$(dirname "$0")/.."
DEST=app/api/static/vendor
CHECK=0
if [ "${1:-}" = "--check" ]; then CHECK=1; fi

WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
cp web/package.json web/package-lock.json "$WORK/"
(cd "$WORK" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error >/dev/null)
M="$WORK/node_modules"
OUT="$WORK/vendor"
mkdir -p "$OUT/images" "$OUT/licenses"

# name  file-in-package  ->  file-in-vendor
cp "$M/leaflet/dist/leaflet.js" "$OUT/leaflet.js"
cp "$M/leaflet/dist/leaflet.css" "$OUT/leaflet.css"
cp "$M/leaflet/dist/images/"*.png "$OUT/images/"  # layer switcher, default marker (LRM's waypoints)
cp "$M/leaflet-polylineoffset/leaflet.polylineoffset.js" "$OUT/leaflet.polylineoffset.js"
cp "$M/leaflet-textpath/leaflet.textpath.js" "$OUT/leaflet.textpath.js"
cp "$M/uplot/dist/uPlot.iife.min.js" "$OUT/uPlot.iife.min.js"
cp "$M/uplot/dist/uPlot.min.css" "$OUT/uPlot.min.css"
# Leaflet Routing Machine (/map/lrm): its browserify bundle, which includes
# osrm-text-instructions, @mapbox/polyline and @mapbox/corslite; its CSS and the two
# icons that CSS names (same folder).
cp "$M/leaflet-routing-machine/dist/leaflet-routing-machine.min.js" \
   "$M/leaflet-routing-machine/dist/leaflet-routing-machine.css" \
   "$M/leaflet-routing-machine/dist/leaflet.routing.icons.png" \
   "$M/leaflet-routing-machine/dist/routing-icon.png" "$OUT/"
# MapLibre GL JS (/map/maplibre): its UMD build (the worker is inlined, started from a
# blob: URL) and CSS; MapLibre GL Directions: its ES module, which inlines
# @placemarkio/polyline's decoder and nanoid (its dist/style.css is empty: not copied).
cp "$M/maplibre-gl/dist/maplibre-gl.js" "$M/maplibre-gl/dist/maplibre-gl.css" "$OUT/"
cp "$M/@maplibre/maplibre-gl-directions/dist/maplibre-gl-directions.js" "$OUT/"
cp "$M/maplibre-gl/LICENSE.txt" "$OUT/licenses/maplibre-gl.txt"  # with its bundled code's
for pkg in leaflet leaflet-polylineoffset leaflet-textpath uplot; do
  cp "$M/$pkg/LICENSE" "$OUT/licenses/$pkg.txt"
done
# LRM's licence, then those of the packages its bundle includes.
{
  cat "$M/leaflet-routing-machine/LICENSE.md"
  for dep in osrm-text-instructions/LICENSE.txt @mapbox/polyline/LICENSE @mapbox/corslite/LICENSE; do
    printf '\n\n---- bundled in dist/leaflet-routing-machine.js: %s ----\n\n' "${dep%/*}"
    cat "$M/$dep"
  done
} > "$OUT/licenses/leaflet-routing-machine.txt"
# The directions plugin's licence, then those of the packages its module inlines
# (@placemarkio/polyline ships no licence file: its package.json says MIT, by Tom MacWright).
{
  cat "$M/@maplibre/maplibre-gl-directions/LICENSE"
  printf '\n\n---- bundled in dist/maplibre-gl-directions.js: @placemarkio/polyline ----\n\n'
  printf 'MIT License (package.json of @placemarkio/polyline %s; author Tom MacWright;\n' \
    "$(node -p 'require(process.argv[1]).version' "$M/@placemarkio/polyline/package.json")"
  printf 'the package ships no licence file).\n'
  printf '\n\n---- bundled in dist/maplibre-gl-directions.js: nanoid ----\n\n'
  cat "$M/nanoid/LICENSE"
} > "$OUT/licenses/maplibre-gl-directions.txt"

chmod -R a-x+X "$OUT"

# VERSIONS.json: what was installed, read back from the packages and the lock.
node - "$WORK" > "$OUT/VERSIONS.json" <<'JS'
const fs = require("fs"), path = require("path");
const dir = process.argv[2];
const lock = JSON.parse(fs.readFileSync(path.join(dir, "package-lock.json"), "utf8"));
const wanted = JSON.parse(fs.readFileSync(path.join(dir, "package.json"), "utf8")).dependencies;
// Packages built into another's dist file (their licences follow its own in licenses/).
const bundles = { "leaflet-routing-machine": ["osrm-text-instructions", "@mapbox/polyline",
                                             "@mapbox/corslite"],
                  "@maplibre/maplibre-gl-directions": ["@placemarkio/polyline", "nanoid"] };
const out = {};
for (const name of Object.keys(wanted).sort()) {
  const pkg = JSON.parse(fs.readFileSync(path.join(dir, "node_modules", name, "package.json"), "utf8"));
  const entry = lock.packages["node_modules/" + name];
  out[name] = { version: pkg.version, license: pkg.license, integrity: entry.integrity,
                homepage: pkg.homepage || null };
  if (bundles[name]) out[name].bundles = bundles[name];
}
process.stdout.write(JSON.stringify(out, null, 2) + "\n");
JS

if [ "$CHECK" = 1 ]; then
  if diff -r "$OUT" "$DEST" >/dev/null; then
    echo "vendor-js: $DEST matches web/package-lock.json"
  else
    diff -rq "$OUT" "$DEST" || true
    echo "vendor-js: $DEST differs from web/package-lock.json: run scripts/vendor-js.sh" >&2
    exit 1
  fi
else
  rm -rf "$DEST"
  cp -r "$OUT" "$DEST"
  echo "vendor-js: wrote $DEST"
  cat "$DEST/VERSIONS.json"
fi

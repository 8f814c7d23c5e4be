#!/usr/bin/env bash
# Vendor the /map page's front-end libraries from the npm registry into the package.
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
cp "$M/leaflet/dist/images/layers.png" "$M/leaflet/dist/images/layers-2x.png" "$OUT/images/"
cp "$M/leaflet-polylineoffset/leaflet.polylineoffset.js" "$OUT/leaflet.polylineoffset.js"
cp "$M/leaflet-textpath/leaflet.textpath.js" "$OUT/leaflet.textpath.js"
cp "$M/uplot/dist/uPlot.iife.min.js" "$OUT/uPlot.iife.min.js"
cp "$M/uplot/dist/uPlot.min.css" "$OUT/uPlot.min.css"
for pkg in leaflet leaflet-polylineoffset leaflet-textpath uplot; do
  cp "$M/$pkg/LICENSE" "$OUT/licenses/$pkg.txt"
done

chmod -R a-x+X "$OUT"

# VERSIONS.json: what was installed, read back from the packages and the lock.
node - "$WORK" > "$OUT/VERSIONS.json" <<'JS'
const fs = require("fs"), path = require("path");
const dir = process.argv[2];
const lock = JSON.parse(fs.readFileSync(path.join(dir, "package-lock.json"), "utf8"));
const wanted = JSON.parse(fs.readFileSync(path.join(dir, "package.json"), "utf8")).dependencies;
const out = {};
for (const name of Object.keys(wanted).sort()) {
  const pkg = JSON.parse(fs.readFileSync(path.join(dir, "node_modules", name, "package.json"), "utf8"));
  const entry = lock.packages["node_modules/" + name];
  out[name] = { version: pkg.version, license: pkg.license, integrity: entry.integrity,
                homepage: pkg.homepage || null };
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

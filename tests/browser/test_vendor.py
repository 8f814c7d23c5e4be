"""The vendored front-end libraries are the ones web/package-lock.json pins (no browser).

``scripts/vendor-js.sh --check`` re-installs them from npm and compares byte for byte;
this test checks, offline, that what is committed says what it is and is what the page
loads.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VENDOR = ROOT / "app" / "api" / "static" / "vendor"


def test_vendored_versions_match_the_lock():
    pinned = json.loads((ROOT / "web" / "package.json").read_text())["dependencies"]
    lock = json.loads((ROOT / "web" / "package-lock.json").read_text())["packages"]
    recorded = json.loads((VENDOR / "VERSIONS.json").read_text())
    assert set(recorded) == set(pinned)
    for name, version in pinned.items():
        entry = lock[f"node_modules/{name}"]
        assert recorded[name]["version"] == version == entry["version"]
        assert recorded[name]["integrity"] == entry["integrity"]
        assert recorded[name]["license"] in ("MIT", "BSD-2-Clause", "BSD-3-Clause", "ISC")
        assert (VENDOR / "licenses" / _licence_file(name)).stat().st_size > 500
    assert "resolved" not in json.dumps(lock), "the lock names no download hosts"


def _licence_file(name: str) -> str:
    """``licenses/<name>.txt``, a scoped package by its bare name (no ``@scope/`` folder)."""
    return f"{name.rsplit('/', 1)[-1]}.txt"


@pytest.mark.parametrize("page", ["map.html", "lrm.html", "maplibre.html"])
def test_page_loads_only_vendored_or_own_files(page):
    html = (ROOT / "app" / "api" / "static" / page).read_text()
    # Every script and style, in the head and the body; only the footer's links go out.
    html = re.sub(r"<footer>.*?</footer>", "", html, flags=re.S)
    refs = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert refs, "no scripts or styles found"
    for ref in refs:
        assert ref.startswith("/"), f"{ref} is not served by ecoroute"
        if ref.startswith("/static/"):
            assert (ROOT / "app" / "api" / ref.lstrip("/")).is_file(), ref
        if ref.endswith(".js") and ref.startswith("/static/") and "/vendor/" not in ref:
            # An ES module's imports load files too (the MapLibre page's plugin).
            js = (ROOT / "app" / "api" / ref.lstrip("/")).read_text()
            for imported in re.findall(r'^import\b[^"\']*["\']([^"\']+)["\']', js, flags=re.M):
                assert imported.startswith("/static/"), f"{ref} imports {imported}"
                assert (ROOT / "app" / "api" / imported.lstrip("/")).is_file(), imported


def test_vendored_file_versions():
    head = (VENDOR / "leaflet.js").read_text()[:200]
    assert "Leaflet 1.9.4" in head
    assert "1.6.32" in json.loads((VENDOR / "VERSIONS.json").read_text())["uplot"]["version"]


def test_leaflet_routing_machine_with_its_bundled_instructions():
    """LRM 3.2.12's dist bundle (browserify) carries osrm-text-instructions, whose v5
    English phrases turn OSRM steps into the itinerary's text, and the polyline decoder;
    the licence file holds LRM's ISC licence and each bundled package's."""
    entry = json.loads((VENDOR / "VERSIONS.json").read_text())["leaflet-routing-machine"]
    assert entry["version"] == "3.2.12" and entry["license"] == "ISC"
    assert entry["bundles"] == ["osrm-text-instructions", "@mapbox/polyline", "@mapbox/corslite"]
    js = (VENDOR / "leaflet-routing-machine.min.js").read_text()
    assert 'arrive:{default:{default:"You have arrived at your {nth} destination"' in js
    assert "invalid version " in js  # osrm-text-instructions' own check of 'v5'
    css = (VENDOR / "leaflet-routing-machine.css").read_text()
    for icon in re.findall(r"url\('([^']+)'\)", css):
        assert (VENDOR / icon).is_file(), icon
    licence = (VENDOR / "licenses" / "leaflet-routing-machine.txt").read_text()
    assert "ISC License" in licence and "Per Liedman" in licence
    for bundled in entry["bundles"]:
        assert f"bundled in dist/leaflet-routing-machine.js: {bundled} ----" in licence
    assert "Project OSRM contributors" in licence


def test_maplibre_gl_and_its_directions_plugin():
    """MapLibre GL JS 5.24.2 (BSD-3-Clause, its licence with the notices of the code it
    contains) and MapLibre GL Directions 0.9.1 (MIT), whose peer dependency (maplibre-gl
    ^5.0.0) the pinned MapLibre meets; the plugin's dist file is an ES module with no
    import (it inlines @placemarkio/polyline's decoder and nanoid), so the page needs no
    bundler and no import map."""
    recorded = json.loads((VENDOR / "VERSIONS.json").read_text())
    lock = json.loads((ROOT / "web" / "package-lock.json").read_text())["packages"]
    gl, plugin = recorded["maplibre-gl"], recorded["@maplibre/maplibre-gl-directions"]
    assert gl["version"] == "5.24.2" and gl["license"] == "BSD-3-Clause"
    assert plugin["version"] == "0.9.1" and plugin["license"] == "MIT"
    assert plugin["bundles"] == ["@placemarkio/polyline", "nanoid"]
    peer = lock["node_modules/@maplibre/maplibre-gl-directions"]["peerDependencies"]
    assert peer == {"maplibre-gl": "^5.0.0"} and gl["version"].split(".")[0] == "5"
    head = (VENDOR / "maplibre-gl.js").read_text()[:300]
    assert "MapLibre GL JS" in head and "/v5.24.2/LICENSE.txt" in head
    assert (VENDOR / "maplibre-gl.css").read_text().count(".maplibregl-map") > 0
    module = (VENDOR / "maplibre-gl-directions.js").read_text()
    assert not re.search(r"^\s*import\b", module, flags=re.M)
    assert re.search(r"^export \{", module, flags=re.M)
    assert 'api: "https://router.project-osrm.org/route/v1"' in module  # its default, replaced
    licence = (VENDOR / "licenses" / "maplibre-gl.txt").read_text()
    assert "Copyright (c) 2023, MapLibre contributors" in licence and "Mapbox" in licence
    licence = (VENDOR / "licenses" / "maplibre-gl-directions.txt").read_text()
    assert "MIT License" in licence and "smellyshovel" in licence
    for bundled in plugin["bundles"]:
        assert f"bundled in dist/maplibre-gl-directions.js: {bundled} ----" in licence
    assert "Tom MacWright" in licence and "Andrey Sitnik" in licence

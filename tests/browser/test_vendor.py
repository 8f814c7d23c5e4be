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
        assert recorded[name]["license"] in ("MIT", "BSD-2-Clause", "ISC")
        assert (VENDOR / "licenses" / f"{name}.txt").stat().st_size > 500
    assert "resolved" not in json.dumps(lock), "the lock names no download hosts"


@pytest.mark.parametrize("page", ["map.html", "lrm.html"])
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

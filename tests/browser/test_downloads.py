"""The map page's GPX and GeoJSON downloads, clicked in a real browser and read back.

The page routes the README trip (Sant Julià de Lòria to Encamp's hillside) with
non-default options (the Zoe, a gentle driver, every signal red, 80 % charge) and
offers the shown routes as files from ``GET /route/v1`` with the same query: the
download is read back (gpxpy, json) and must be the page's routes, not the defaults'.
"""

from __future__ import annotations

import json

import pytest

ORIGIN = (42.4636, 1.4913)
DESTINATION = (42.5440, 1.5960)
ROUTE_TIMEOUT_MS = 90_000  # the first route of a fresh server computes the edge weights
QUERY = (
    f"?region=andorra&vehicle=zoe-2022&accel=1.5&signals=red&k=3&soc=80&reserve=10"
    f"&o={ORIGIN[0]},{ORIGIN[1]}&d={DESTINATION[0]},{DESTINATION[1]}"
)


def _routed(page, server: str) -> dict:
    page.goto(f"{server}/map{QUERY}")
    page.wait_for_function(
        "window.ecoroute && ecoroute.result !== null || document.querySelector('#status.error')",
        timeout=ROUTE_TIMEOUT_MS,
    )
    assert not page.locator("#status.error").count(), page.locator("#status").inner_text()
    assert page.locator("#downloads").is_visible()
    return page.evaluate("ecoroute.result")


def _download(page, selector: str):
    with page.expect_download() as info:
        page.click(selector)
    return info.value


def test_gpx_download_is_the_page_eco_route(page, server):
    """The GPX holds the eco route the page shows: one track point per vertex of its
    geometry (1e-6° roundings apart), its length within 1 %, heights from the DEM (the
    trip climbs from ~916 m to ~1 397 m), the snapped ends as waypoints, and its energy."""
    import gpxpy

    result = _routed(page, server)
    eco = result["routes"][0]
    assert eco["eco"] and eco["rank"] == 1
    href = page.get_attribute("#dl-gpx", "href")
    assert href.startswith("/route/v1/zoe-2022/") and "format=gpx" in href
    for option in ("max_accel=1.5", "signals=red", "soc_start_pct=80", "soc_reserve_pct=10"):
        assert option in href

    download = _download(page, "#dl-gpx")
    assert download.suggested_filename == "eco-route.gpx"
    with open(download.path(), encoding="utf-8") as f:
        gpx = gpxpy.parse(f)
    (track,) = gpx.tracks
    points = [p for seg in track.segments for p in seg.points]
    coords = eco["geometry"]["coordinates"]
    assert len(points) == len(coords)
    for p, c in ((points[0], coords[0]), (points[-1], coords[-1])):
        assert (p.longitude, p.latitude) == pytest.approx(c, abs=2e-6)
    assert all(
        abs(p.longitude - c[0]) <= 2e-6 and abs(p.latitude - c[1]) <= 2e-6
        for p, c in zip(points, coords, strict=True)
    )
    assert track.length_2d() == pytest.approx(eco["distance_m"], rel=0.01)
    assert 890 < points[0].elevation < 940 and 1380 < points[-1].elevation < 1430
    assert f"zoe-2022: {eco['energy_kwh']:.3f} kWh" in track.description
    snap = result["snap"]
    assert [w.name for w in gpx.waypoints] == ["start", "end"]
    for w, which in zip(gpx.waypoints, ("origin", "destination"), strict=True):
        assert (w.latitude, w.longitude) == pytest.approx(
            (snap[which]["lat"], snap[which]["lon"]), abs=2e-6
        )
    page.watch.assert_clean()


def test_geojson_download_is_every_page_route(page, server):
    """The GeoJSON holds every route the page shows, in its order, each with the page's
    geometry and figures (energy, time, length, arrival charge of the same options)."""
    result = _routed(page, server)
    routes = result["routes"]
    assert len(routes) >= 2
    download = _download(page, "#dl-geojson")
    assert download.suggested_filename == "eco-routes.geojson"
    with open(download.path(), encoding="utf-8") as f:
        fc = json.load(f)
    assert fc["type"] == "FeatureCollection"
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    assert len(lines) == len(routes)
    for f, r in zip(lines, routes, strict=True):
        got, want = f["geometry"]["coordinates"], r["geometry"]["coordinates"]
        assert len(got) == len(want)
        assert got[0] == pytest.approx(want[0], abs=2e-6)
        assert got[-1] == pytest.approx(want[-1], abs=2e-6)
        props = f["properties"]
        assert props["rank"] == r["rank"]
        assert props["energy_kwh"] == r["energy_kwh"]
        assert props["energy_full_kwh"] == r["energy_full_kwh"]
        assert props["duration"] == pytest.approx(r["ttt_s"], abs=0.1)
        assert props["distance"] == pytest.approx(r["distance_m"], rel=1e-4)
        assert props["soc_arrival_pct"] == r["soc_arrival_pct"]
    points = [f for f in fc["features"] if f["geometry"]["type"] == "Point"]
    assert [p["properties"]["waypoint"] for p in points] == ["start", "end"]
    page.watch.assert_clean()

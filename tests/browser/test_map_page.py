"""The /map page in a real browser (Chromium via Playwright) against a real server.

What a user does: open the page on Andorra, click an origin and a destination, see
every candidate route drawn and the table filled, pick another route, read its
profile charts and hover them (the place shows on the map), inspect a road, and
meet an API error in words. Any API error, console error, page exception or request
leaving the machine (a CDN, a tile server) during the normal flow fails the test.

Points (the README's example, on the default 2021 Andorra): Sant Julià de Lòria
(42.4636 N, 1.4913 E) to Encamp's hillside (42.5440 N, 1.5960 E), 337 m from the nearest
drivable road, so snapping shows; three routes.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import httpx
import pytest

ORIGIN = (42.4636, 1.4913)
DESTINATION = (42.5440, 1.5960)
ROUTE_TIMEOUT_MS = 90_000  # the first route of a fresh server computes the edge weights
DOCS_SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "map_page.png"


def _open(page, server: str, query: str = "") -> None:
    page.goto(f"{server}/map{query}")
    page.wait_for_function("window.ecoroute && window.ecoroute.ready === true", timeout=60_000)


def _click_latlon(page, lat: float, lon: float) -> None:
    """A real mouse click on the map where (lat, lon) is drawn."""
    pt = page.evaluate(f"(() => {{ const p = ecoroute.map.latLngToContainerPoint([{lat}, {lon}]);"
                       " return [p.x, p.y]; })()")  # fmt: skip
    box = page.locator("#map").bounding_box()
    assert 0 < pt[0] < box["width"] and 0 < pt[1] < box["height"], "point not in view"
    page.mouse.click(box["x"] + pt[0], box["y"] + pt[1])


def _wait_routes(page) -> None:
    page.wait_for_function(
        "ecoroute.result !== null && document.querySelectorAll('#routes tbody tr').length > 0"
        " || document.querySelector('#status.error') !== null",
        timeout=ROUTE_TIMEOUT_MS,
    )


def test_route_compare_profile_and_hover(page, server, artifacts):
    _open(page, server)
    state = page.evaluate("({n: ecoroute.basemapFeatures, edges: ecoroute.edges.length})")
    assert state["n"] > 1000, "the basemap from the Andorra extract was not drawn"
    assert state["edges"] > 1000, "the energy-coloured routing graph was not drawn"
    # The region map, a scale bar, the legend and the layer switcher are there.
    assert page.locator(".leaflet-control-scale-line").is_visible()
    assert "kWh/km" in page.locator("#legend").inner_text()
    assert "OpenStreetMap tiles" in page.locator(".leaflet-control-layers").inner_text()
    assert page.locator(".place-label", has_text="Encamp").count() == 1

    _click_latlon(page, *ORIGIN)
    page.wait_for_function("ecoroute.origin !== null")
    _click_latlon(page, *DESTINATION)
    _wait_routes(page)
    assert not page.locator("#status.error").count(), page.locator("#status").inner_text()
    page.wait_for_function("ecoroute.profiles !== null", timeout=ROUTE_TIMEOUT_MS)
    result = page.evaluate("ecoroute.result")
    routes = result["routes"]
    assert len(routes) >= 2

    # Every candidate is drawn, each visible on the map, the selected one (eco) on top.
    lines = page.locator("path.route-line")
    assert lines.count() == len(routes)
    for i in range(lines.count()):
        box = lines.nth(i).bounding_box()
        assert box and box["width"] > 20 and box["height"] > 20
    assert "route-1" in lines.last.get_attribute("class")

    # The table: one row per route, both energies, time, distance, stops, Pareto.
    head = page.locator("#routes thead").inner_text()
    assert "Battery energy, predicted" in head and "Battery energy, full model" in head
    rows = page.locator("#routes tbody tr")
    assert rows.count() == len(routes)
    for i, r in enumerate(routes):
        cells = rows.nth(i).locator("td")
        assert cells.nth(2).inner_text() == f"{r['energy_kwh']:.3f}"
        assert cells.nth(3).inner_text() == f"{r['energy_full_kwh']:.3f}"
        assert cells.nth(4).inner_text() == f"{r['ttt_s'] / 60:.1f}"
        assert cells.nth(5).inner_text() == f"{r['distance_m'] / 1000:.2f}"
        assert cells.nth(9).inner_text() == ("yes" if r["pareto"] else "no")
        assert cells.nth(10).inner_text() == ("yes" if r["feasible"] else "⚠ no")
    eco = next(i for i, r in enumerate(routes) if r["eco"])
    assert "eco" in rows.nth(eco).inner_text()

    # Snapping: the destination is 337 m from the road and the page says so.
    snapped = result["snap"]["destination"]["distance_m"]
    assert snapped > 300
    assert f"snapped {snapped:.0f} m" in page.locator("#snaps").inner_text()
    assert page.locator(".snap-tip.far", has_text=f"{snapped:.0f} m").count() == 1

    # Select route 2: it is drawn on top, the row is marked, its charts are shown.
    rows.nth(1).click()
    page.wait_for_function("ecoroute.selected === 1 && ecoroute.charts.length === 3")
    assert "selected" in rows.nth(1).get_attribute("class")
    assert "route-2" in page.locator("path.route-line").last.get_attribute("class")
    assert "Route 2" in page.locator("#charts-title").inner_text()
    assert page.locator("#charts .uplot").count() == 3
    legends = page.locator("#charts .u-legend").all_inner_texts()
    assert "speed limit" in legends[0] and "elevation" in legends[1]
    assert "predicted" in legends[2] and "full model" in legends[2]
    prof = page.evaluate("ecoroute.profiles[1]")
    assert abs(prof["x_m"][-1] - routes[1]["distance_m"]) < 1

    # Hovering the speed chart puts a marker on the map at that sample's place.
    over = page.locator("#chart-speed .u-over").bounding_box()
    page.mouse.move(over["x"] + over["width"] * 0.6, over["y"] + over["height"] / 2)
    page.wait_for_function("ecoroute.charts[0].cursor.idx != null")
    idx = page.evaluate("ecoroute.charts[0].cursor.idx")
    assert page.locator("path.hover-marker").count() == 1, "no hover marker on the map"
    marker = page.evaluate(
        "(() => { const p = ecoroute.hoverMarker.getLatLng(); return [p.lat, p.lng]; })()"
    )
    assert marker == pytest.approx([prof["lat"][idx], prof["lon"][idx]], abs=1e-9)
    assert 0.4 * len(prof["x_m"]) < idx < 0.8 * len(prof["x_m"])
    assert "km/h" in page.locator(".hover-tip").inner_text()
    # The other charts follow the cursor (synchronized), showing the values there.
    assert page.evaluate("ecoroute.charts[2].cursor.idx") == idx

    page.screenshot(path=artifacts / "map_route_selected.png")
    if os.environ.get("ECOROUTE_UPDATE_DOCS"):
        shutil.copy(artifacts / "map_route_selected.png", DOCS_SCREENSHOT)
    page.watch.assert_clean()


def test_battery_charge_in_the_table_and_its_chart(page, server, artifacts):
    """From 25 % of the Leaf's 24 kWh, the ~4 kWh climb to Encamp (about 17 % of it)
    leaves less than the 10 % reserve: the table says so and the SoC chart shows it."""
    _open(page, server)
    page.fill("#soc", "25")
    page.fill("#reserve", "10")
    _click_latlon(page, *ORIGIN)
    page.wait_for_function("ecoroute.origin !== null")
    _click_latlon(page, *DESTINATION)
    _wait_routes(page)
    page.wait_for_function("ecoroute.profiles !== null && ecoroute.charts.length === 4",
                           timeout=ROUTE_TIMEOUT_MS)  # fmt: skip
    routes = page.evaluate("ecoroute.result")["routes"]
    assert "Battery on arrival" in page.locator("#routes thead").inner_text()
    rows = page.locator("#routes tbody tr")
    for i, r in enumerate(routes):
        assert r["soc_arrival_pct"] < 10 and r["reachable"] is False
        cell = rows.nth(i).locator("td").nth(11).inner_text()
        assert cell == f"{r['soc_arrival_pct']:.1f} % ⚠ no"
        assert rows.nth(i).locator("td").nth(10).inner_text() == "yes"  # drivable, not reachable
    assert "reserve" in page.locator("#route-notes").inner_text()
    status = page.locator("#status").inner_text()
    assert "None of them keeps the battery above the reserve" in status
    assert "cannot be driven" not in status
    assert page.locator("#chart-soc").is_visible()
    legend = page.locator("#chart-soc .u-legend").inner_text()
    assert "charge" in legend and "reserve" in legend
    prof = page.evaluate("ecoroute.profiles[0]")
    assert prof["soc_pct"][0] == 25.0
    assert prof["soc_pct"][-1] == pytest.approx(routes[0]["soc_arrival_pct"], abs=0.6)
    assert "soc=25" in page.url and "reserve=10" in page.url  # the shareable link keeps them
    page.screenshot(path=artifacts / "map_battery.png")
    page.watch.assert_clean()


def test_with_one_route_the_page_names_the_fastest_it_does_not_show(page, server):
    """k = 1 returns the eco route alone; the saving is against a fastest route the
    answer summarises (`fastest`), and the page says so with its time and energy."""
    o, d = ",".join(map(str, ORIGIN)), ",".join(map(str, DESTINATION))
    _open(page, server, f"?region=andorra&k=1&o={o}&d={d}")
    _wait_routes(page)
    result = page.evaluate("ecoroute.result")
    assert len(result["routes"]) == 1 and result["fastest"]["rank"] is None
    text = page.locator("#status").inner_text()
    minutes = f"{result['fastest']['ttt_s'] / 60:.1f} min"
    assert "against the fastest route (not shown: " in text and minutes in text
    page.watch.assert_clean()


def test_eco_and_fastest_nearly_one_route_are_called_so(page, server):
    """Two points of the valley road (seeded pairs_in_band, seed 21) whose eco and fastest
    routes are two road edges apart, 99.6 % of their length shared: the page says so."""
    _open(page, server, "?region=andorra&k=3&o=42.536247,1.529729&d=42.562037,1.597814")
    _wait_routes(page)
    result = page.evaluate("ecoroute.result")
    apart = result["eco_fastest_edges_apart"]
    assert 0 < apart <= 2
    text = page.locator("#status").inner_text()
    assert f"nearly one route: {apart} road edge" in text
    page.watch.assert_clean()


def test_typed_points_drag_and_edge_inspection(page, server, artifacts):
    _open(page, server, "?signals=red")
    page.fill("#origin", f"{ORIGIN[0]}, {ORIGIN[1]}")
    page.fill("#destination", "42.5355, 1.5830")
    page.click("#go")
    _wait_routes(page)
    assert not page.locator("#status.error").count(), page.locator("#status").inner_text()
    first = page.evaluate("ecoroute.result.routes[0].distance_m")

    # Drag the destination marker along the valley: the page routes again.
    page.evaluate("void ecoroute.map.setView([42.5355, 1.583], 16)")
    page.wait_for_timeout(300)
    marker = page.locator(".endpoint-b").bounding_box()
    seq = page.evaluate("ecoroute.seq")
    x, y = marker["x"] + marker["width"] / 2, marker["y"] + marker["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y - 40, steps=8)
    page.mouse.up()
    page.wait_for_function(f"ecoroute.seq > {seq} && ecoroute.result !== null",
                           timeout=ROUTE_TIMEOUT_MS)  # fmt: skip
    moved = page.evaluate("ecoroute.destination")
    assert moved != [42.5355, 1.583]
    assert page.input_value("#destination") == f"{moved[0]:.5f}, {moved[1]:.5f}"
    assert page.evaluate("ecoroute.result.routes[0].distance_m") != first

    # Inspect a road: in inspect mode a click on a coloured road shows its energy.
    page.check("input[name=mode][value=inspect]")
    page.evaluate("void ecoroute.map.setView([42.5085, 1.5365], 17)")
    page.wait_for_timeout(400)
    edge = page.evaluate(
        "(() => { const b = ecoroute.map.getBounds().pad(-0.25);"
        " const f = ecoroute.edges.filter((f) => f.properties.length_m > 80 &&"
        "   f.geometry.coordinates.every(([x, y]) => b.contains([y, x])))"
        "  .sort((a, b) => b.properties.length_m - a.properties.length_m)[0];"
        " const c = f.geometry.coordinates; const m = c[Math.floor(c.length / 2)];"
        " return {u: f.properties.u, v: f.properties.v, lat: m[1], lon: m[0]}; })()"
    )
    _click_latlon(page, edge["lat"], edge["lon"])
    card = page.locator(".leaflet-popup .edge-card")
    card.wait_for(timeout=30_000)
    text = card.inner_text()
    assert "Energy (driving along it)" in text and "Turn out of it" in text
    # Whichever direction was on top was inspected: check its figures against the API.
    u, v = (int(s) for s in text.split("OSM ")[1].split("\n")[0].split(" (")[0].split(" → "))
    assert {u, v} == {edge["u"], edge["v"]} or (u, v) == (edge["u"], edge["v"])
    api = httpx.get(f"{server}/edges/{u}/{v}/energy",
                    params={"region": "andorra", "signals": "red"}).json()  # fmt: skip
    assert f"{api['energy_kwh'] * 1000:.1f} Wh" in text
    assert f"{api['time_s']:.1f} s" in text
    assert f"{api['grade'] * 100:.1f} %" in text
    assert card.locator(".turns tr").count() == 1 + max(1, len(api["turns"]))
    page.screenshot(path=artifacts / "map_edge_inspection.png")
    page.watch.assert_clean()


def test_api_errors_are_shown_in_words(page, server, artifacts):
    _open(page, server)
    # A typing mistake is caught on the page, before any request.
    page.fill("#origin", "42.5063; east")
    page.fill("#destination", "42.54, 1.59")
    page.click("#go")
    status = page.locator("#status.error")
    status.wait_for()
    assert "Origin" in status.inner_text() and "two numbers" in status.inner_text()
    assert page.evaluate("ecoroute.errors.length") == 0

    # A point far from every road: the server's 404 is shown in its own words.
    far = {"lat": 42.70, "lon": 1.40}
    body = {"origin": {"lat": ORIGIN[0], "lon": ORIGIN[1]}, "destination": far,
            "region": "andorra"}  # fmt: skip
    expected = httpx.post(f"{server}/route", json=body).json()["detail"][0]
    assert expected["loc"] == ["body", "destination"]
    page.fill("#origin", f"{ORIGIN[0]}, {ORIGIN[1]}")
    page.fill("#destination", f"{far['lat']}, {far['lon']}")
    page.click("#go")
    page.wait_for_function("ecoroute.errors.length > 0", timeout=ROUTE_TIMEOUT_MS)
    text = page.locator("#status.error").inner_text()
    assert "No route" in text and expected["msg"] in text
    assert page.locator("path.route-line").count() == 0
    page.screenshot(path=artifacts / "map_api_error.png")
    page.watch.assert_clean(allow_api_errors=True)
    assert page.watch.api_errors and all(" 404 " in f" {e} " for e in page.watch.api_errors)


def test_favicon_and_static_files_are_served(server):
    ico = httpx.get(f"{server}/favicon.ico")
    assert ico.status_code == 200 and ico.headers["content-type"] == "image/x-icon"
    assert ico.content[:4] == b"\x00\x00\x01\x00"  # the ICO header
    page = httpx.get(f"{server}/map").text
    for src in ("/static/vendor/leaflet.js", "/static/vendor/uPlot.iife.min.js", "/static/map.js"):
        assert src in page
        assert httpx.get(f"{server}{src}").status_code == 200
    assert (
        "http://" not in page.split("<footer>")[0] and "https://" not in page.split("<footer>")[0]
    )
    assert httpx.get(f"{server}/static/../page.py").status_code == 404

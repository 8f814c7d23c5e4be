"""/map/maplibre: MapLibre GL Directions (0.9.1, npm, unmodified) shows our routes in
Chromium, on a MapLibre GL JS 5.24.2 map (WebGL: headless Chromium's SwiftShader).

MapLibre GL Directions is a third-party OSRM client: it asks ``GET /route/v1`` as it asks
OSRM, decodes each route's geometry and draws the routes in its own GeoJSON source. What a
user of it sees must be what the service answers: the selected line is ``POST /route``'s
eco route, the alternatives are drawn beside it, the caption carries each route's energy.
The map's style is the region's ``/basemap``; nothing may be fetched from outside the
server (no CDN, no tiles, no glyphs, no OSRM demo server).

Trip: the README's, Sant Julià de Lòria (42.4636 N, 1.4913 E) to Encamp's hillside
(42.5440 N, 1.5960 E), the page's default.
"""

from __future__ import annotations

import io

import httpx
import numpy as np
import pytest

ORIGIN = (42.4636, 1.4913)
DESTINATION = (42.5440, 1.5960)
ROUTE_TIMEOUT_MS = 90_000  # the first route of a fresh server computes the edge weights
SOURCE = "maplibre-gl-directions"  # the plugin's GeoJSON source (its default sourceName)
ROUTELINE_RGB = (0x7B, 0x51, 0xF8)  # the plugin's selected-route colour for "driving"


def _open(page, server: str, query: str = "") -> dict:
    """Open the page, wait until the plugin has drawn its routes, and return the
    /route/v1 request and answer it had."""
    with page.expect_response(lambda r: "/route/v1/" in r.url, timeout=ROUTE_TIMEOUT_MS) as resp:
        page.goto(f"{server}/map/maplibre{query}")
    page.wait_for_function("window.mlx && mlx.ready === true", timeout=ROUTE_TIMEOUT_MS)
    assert page.evaluate("mlx.error") is None, page.locator("#caption").inner_text()
    asked = [u for u in page.watch.requests if "/route/v1/" in u]
    assert asked == [resp.value.url]  # one request, the one the plugin's subclass saw
    assert page.evaluate("mlx.url") == resp.value.url
    assert resp.value.status == 200
    answer = resp.value.json()
    assert answer["code"] == "Ok"
    assert page.evaluate("mlx.answer") == answer  # what the page shows is this answer
    return {"url": resp.value.url, "answer": answer}


def _drawn(page) -> list[dict]:
    """The route lines in the plugin's map source, as MapLibre holds them."""
    return page.evaluate(
        f"""async () => (await mlx.map.getSource({SOURCE!r}).getData()).features
            .filter((f) => f.geometry.type === "LineString" && f.properties.route)
            .map((f) => ({{ route: f.properties.route, index: f.properties.routeIndex,
                           coordinates: f.geometry.coordinates }}))"""
    )


def _unique(lonlat: np.ndarray, decimals: int) -> np.ndarray:
    r = np.round(lonlat, decimals)
    keep = np.concatenate(([True], np.any(np.diff(r, axis=0) != 0, axis=1)))
    return r[keep]


def _post_route(server: str, **options) -> list[dict]:
    body = {"origin": {"lat": ORIGIN[0], "lon": ORIGIN[1]},
            "destination": {"lat": DESTINATION[0], "lon": DESTINATION[1]}, "k": 3,
            **options}  # fmt: skip
    return httpx.post(f"{server}/route", json=body, timeout=60).json()["routes"]


def test_plugin_draws_our_eco_route_and_alternatives(page, server, artifacts):
    """The plugin asks /route/v1 for the README trip (full geometry, polyline6,
    alternatives) and gets an answer; the selected line it draws is POST /route's eco
    route vertex for vertex within 1e-6° (polyline6's precision; the brief asks 1e-5°),
    each alternative is drawn as ALT, the caption shows every route's energy, and the
    WebGL canvas shows the selected line's colour."""
    got = _open(page, server)
    url, routes = got["url"], got["answer"]["routes"]
    assert f"/route/v1/driving/{ORIGIN[1]},{ORIGIN[0]};{DESTINATION[1]},{DESTINATION[0]}?" in url
    for option in ("alternatives=true", "overview=full", "geometries=polyline6"):
        assert option in url
    assert len(routes) >= 2

    lines = _drawn(page)
    assert {line["index"] for line in lines} == set(range(len(routes)))
    selected = [line for line in lines if line["route"] == "SELECTED"]
    assert {line["index"] for line in selected} == {0}
    assert all(line["route"] == "ALT" for line in lines if line["index"] != 0)
    assert page.evaluate("mlx.directions.routelines.length") == len(routes)

    eco = _post_route(server)[0]
    assert eco["eco"] and routes[0]["eco"]
    assert routes[0]["energy_kwh"] == eco["energy_kwh"]
    # The plugin cuts a route into one line per leg (and per congestion level), which
    # meet at a shared point: join them and drop repeated points, on both sides.
    line = _unique(np.concatenate([np.asarray(s["coordinates"]) for s in selected]), 6)
    want = _unique(np.asarray(eco["geometry"]["coordinates"]), 6)
    assert len(line) == len(want)
    assert np.abs(line - want).max() <= 1e-6 + 1e-9
    assert len(line) > 200  # the full geometry, not a simplified overview

    caption = page.locator("#caption").inner_text()
    assert f"{len(routes)} routes for driving" in caption
    for i, route in enumerate(routes):
        assert route["energy_kwh"] == route["weight"] and route["weight_name"] == "energy"
        assert f"Route {i + 1}" in caption and f"{route['energy_kwh']:.3f} kWh" in caption
    assert "Route 1 (eco)" in caption
    assert page.locator("#caption li.selected").inner_text().startswith("Route 1 (eco)")

    page.wait_for_function("mlx.basemapFeatures > 1000", timeout=30_000)  # the region map
    page.wait_for_function("mlx.map.loaded() && !mlx.map.isMoving()")
    page.wait_for_timeout(500)  # the last frame after the basemap's data
    shot = page.screenshot(path=artifacts / "maplibre_directions.png")
    assert _pixels_of(shot, ROUTELINE_RGB) > 1000  # drawn by WebGL, not only held in JS
    page.watch.assert_clean()
    assert all(u.startswith(server) for u in page.watch.requests)


def _pixels_of(png: bytes, rgb: tuple[int, int, int], tol: int = 12) -> int:
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return int((np.abs(img - np.asarray(rgb)).max(axis=2) <= tol).sum())


def test_clicking_an_alternative_selects_it(page, server):
    """A click on an alternative's line (the plugin's interactive mode) makes it the
    selected route, with no new request, and the caption follows."""
    routes = _open(page, server)["answer"]["routes"]
    lines = _drawn(page)
    sel = np.concatenate([np.asarray(x["coordinates"]) for x in lines if x["route"] == "SELECTED"])
    alt = next(x for x in lines if x["route"] == "ALT")
    # The alternative's point farthest from the selected line, at street zoom.
    far = max(alt["coordinates"], key=lambda c: np.hypot(*(sel - c).T).min())
    page.evaluate("(c) => mlx.map.jumpTo({ center: c, zoom: 17 })", far)
    page.wait_for_function("mlx.map.loaded() && !mlx.map.isMoving()")
    page.wait_for_timeout(300)
    point = page.evaluate(
        """(c) => { const p = mlx.map.project(c); return { x: p.x, y: p.y }; }""", far
    )
    point["index"] = alt["index"]
    assert np.hypot(*(sel - far).T).min() > 2e-4  # ~20 m away: the click is the ALT line's
    page.mouse.move(point["x"], point["y"])
    page.mouse.click(point["x"], point["y"])
    page.wait_for_function(f"mlx.selected === {point['index']}", timeout=10_000)
    chosen = page.locator("#caption li.selected").inner_text()
    assert chosen.startswith(f"Route {point['index'] + 1}")
    assert f"{routes[point['index']]['energy_kwh']:.3f} kWh" in chosen
    assert {line["index"] for line in _drawn(page) if line["route"] == "SELECTED"} == {
        point["index"]
    }
    assert len([u for u in page.watch.requests if "/route/v1/" in u]) == 1
    page.watch.assert_clean()


def test_vehicle_and_options_go_to_the_service(page, server):
    """``/map/maplibre?vehicle=zoe-2022&max_accel=1.5&soc_start_pct=80``: the plugin asks
    for the Zoe as OSRM's profile with our options among its request options, and the
    caption shows the energies and charge on arrival of POST /route with the same options."""
    got = _open(page, server, "?vehicle=zoe-2022&max_accel=1.5&soc_start_pct=80")
    assert "/route/v1/zoe-2022/" in got["url"]
    assert "max_accel=1.5" in got["url"] and "soc_start_pct=80" in got["url"]
    ours = _post_route(server, vehicle="zoe-2022", max_accel=1.5, soc_start_pct=80)
    shown = got["answer"]["routes"]
    assert [r["energy_kwh"] for r in shown] == [r["energy_kwh"] for r in ours]
    assert shown[0]["distance"] == pytest.approx(ours[0]["distance_m"], abs=0.1)
    caption = page.locator("#caption").inner_text()
    assert "for zoe-2022" in caption
    for r in ours:
        assert f"{r['energy_kwh']:.3f} kWh" in caption
    assert f"{ours[0]['soc_arrival_pct']:.1f} % on arrival" in caption
    page.watch.assert_clean()


def test_an_osrm_error_is_shown_in_the_service_words(page, server):
    """An unknown profile is OSRM's 400 ``InvalidValue``; the plugin throws the answer's
    message and its setWaypoints swallows it; the page shows the message and draws no
    route."""
    page.goto(f"{server}/map/maplibre?vehicle=no-such-car")
    page.wait_for_function("window.mlx && mlx.ready === true", timeout=ROUTE_TIMEOUT_MS)
    answer = httpx.get(page.evaluate("mlx.url"), timeout=60).json()
    assert answer["code"] == "InvalidValue"
    assert answer["message"].startswith("unknown profile 'no-such-car'")
    assert page.evaluate("mlx.error") == answer["message"]
    caption = page.locator("#caption .error").inner_text()
    assert caption == f"No route: {answer['message']}"
    assert _drawn(page) == []
    assert not page.watch.page_errors and not page.watch.outside
    assert page.watch.api_errors and all(e.startswith("400 ") for e in page.watch.api_errors)

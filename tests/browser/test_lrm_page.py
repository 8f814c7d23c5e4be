"""/map/lrm: Leaflet Routing Machine (3.2.12, npm, unmodified) shows our routes in Chromium.

LRM is a third-party OSRM client: its own OSRM v1 router asks ``GET /route/v1`` with
``steps=true`` as it asks OSRM, and its bundled osrm-text-instructions writes the
itinerary from our steps. What a user of LRM sees must be what the service answers:
one itinerary row per step with the sentence for its maneuver and road, the energy of
each route, and a route line that is ``POST /route``'s eco route. Nothing may be fetched
from outside the server (no CDN, no tiles, no OSRM demo server).

Trip: the README's, Sant Julià de Lòria (42.4636 N, 1.4913 E) to Encamp's hillside
(42.5440 N, 1.5960 E), the page's default.
"""

from __future__ import annotations

import httpx
import numpy as np
import pytest

ORIGIN = (42.4636, 1.4913)
DESTINATION = (42.5440, 1.5960)
ROUTE_TIMEOUT_MS = 90_000  # the first route of a fresh server computes the edge weights
ORDINALS = {1: "1st", 2: "2nd", 3: "3rd", 4: "4th", 5: "5th"}


def _open(page, server: str, query: str = "") -> dict:
    """Open the page, wait for LRM's routes, and return the OSRM answer LRM was given."""
    with page.expect_response(lambda r: "/route/v1/" in r.url, timeout=ROUTE_TIMEOUT_MS) as resp:
        page.goto(f"{server}/map/lrm{query}")
    page.wait_for_function("window.lrm && lrm.ready === true", timeout=ROUTE_TIMEOUT_MS)
    assert page.evaluate("lrm.error") is None, page.locator("#caption").inner_text()
    asked = [u for u in page.watch.requests if "/route/v1/" in u]
    assert len(asked) == 1, asked  # one request: no second one on zooming
    answer = resp.value.json()
    assert answer["code"] == "Ok"
    return {"url": resp.value.url, "answer": answer}


def _steps(route: dict) -> list[dict]:
    return [s for leg in route["legs"] for s in leg["steps"]]


def test_itinerary_shows_our_instructions(page, server, artifacts):
    """Each route's itinerary has one row per step of /route/v1's answer, in order: the
    first "Head <direction>", each roundabout "take the <n>th exit", every road the step
    names or numbers in its sentence, and the last "You have arrived at your destination";
    each route's summary carries its energy."""
    got = _open(page, server)
    url, routes = got["url"], got["answer"]["routes"]
    # LRM asked as it asks OSRM: steps, alternatives, no overview (lines from the steps).
    assert f"/route/v1/driving/{ORIGIN[1]},{ORIGIN[0]};{DESTINATION[1]},{DESTINATION[0]}?" in url
    for option in ("steps=true", "alternatives=true", "overview=false"):
        assert option in url
    assert len(routes) >= 2

    alts = page.locator(".leaflet-routing-alt")
    assert alts.count() == len(routes)
    for i, route in enumerate(routes):
        steps = _steps(route)
        rows = alts.nth(i).locator("tbody tr")
        assert rows.count() == len(steps), f"route {i + 1}"
        texts = rows.locator("td:nth-child(2)").all_inner_texts()
        assert texts[0].startswith("Head ") and steps[0]["maneuver"]["type"] == "depart"
        assert texts[-1] == "You have arrived at your destination"
        for text, step in zip(texts, steps, strict=True):
            m = step["maneuver"]
            if m["type"] in ("roundabout", "rotary"):
                assert f"take the {ORDINALS[m['exit']]} exit" in text, (text, step)
            if m["type"] != "arrive":
                for road in (step["name"], step.get("ref")):
                    assert not road or road.lower() in text.lower(), (text, step)
        summary = alts.nth(i).locator("h3").inner_text()
        assert f"{route['energy_kwh']:.3f} kWh" in summary
        assert route["energy_kwh"] == route["weight"] and route["weight_name"] == "energy"
    caption = page.locator("#caption").inner_text()
    assert f"{routes[0]['energy_kwh']:.3f} kWh" in caption and "(eco)" in caption
    assert "Enter the traffic circle" in page.locator(".leaflet-routing-alt").first.inner_text()

    page.wait_for_function("lrm.basemapFeatures > 1000", timeout=30_000)  # the region map
    page.screenshot(path=artifacts / "lrm_itinerary.png")
    page.watch.assert_clean()
    assert all(u.startswith(server) for u in page.watch.requests)


def test_route_line_is_the_eco_route(page, server):
    """The line LRM draws (its steps' polyline geometries, joined) is POST /route's eco
    route vertex for vertex, within the 1e-5° of OSRM's polyline precision."""
    _open(page, server)
    drawn = page.evaluate(
        "lrm.line.getLayers().filter((l) => l.options.className === 'lrm-route')[0]"
        ".getLatLngs().map((p) => [p.lat, p.lng])"
    )
    assert page.evaluate("lrm.selected.index") == 0
    body = {"origin": {"lat": ORIGIN[0], "lon": ORIGIN[1]},
            "destination": {"lat": DESTINATION[0], "lon": DESTINATION[1]}, "k": 3}  # fmt: skip
    eco = httpx.post(f"{server}/route", json=body, timeout=60).json()["routes"][0]
    assert eco["eco"]
    assert page.evaluate("lrm.selected.energy.kwh") == eco["energy_kwh"]
    # Steps meet at their maneuver points (each such point twice) and the polyline
    # rounds to 1e-5°: compare both lines with repeated points dropped at that rounding.
    line = _unique(np.asarray(drawn))
    want = _unique(np.asarray(eco["geometry"]["coordinates"])[:, ::-1])
    assert len(line) == len(want)
    assert np.abs(line - want).max() <= 1e-5 + 1e-9
    assert len(line) > 200  # the full geometry, not a simplified overview
    page.watch.assert_clean()


def _unique(latlon: np.ndarray) -> np.ndarray:
    r = np.round(latlon, 5)
    keep = np.concatenate(([True], np.any(np.diff(r, axis=0) != 0, axis=1)))
    return r[keep]


def test_vehicle_and_options_go_to_the_service(page, server):
    """``/map/lrm?vehicle=zoe-2022&max_accel=1.5&soc_start_pct=80``: LRM asks for the Zoe
    as OSRM's profile with our options as extra parameters, and the page shows the
    answer's energies and charge on arrival, those of POST /route with the same options."""
    got = _open(page, server, "?vehicle=zoe-2022&max_accel=1.5&soc_start_pct=80")
    assert "/route/v1/zoe-2022/" in got["url"]
    assert "max_accel=1.5" in got["url"] and "soc_start_pct=80" in got["url"]
    body = {"origin": {"lat": ORIGIN[0], "lon": ORIGIN[1]},
            "destination": {"lat": DESTINATION[0], "lon": DESTINATION[1]}, "k": 3,
            "vehicle": "zoe-2022", "max_accel": 1.5, "soc_start_pct": 80}  # fmt: skip
    ours = httpx.post(f"{server}/route", json=body, timeout=60).json()["routes"]
    shown = page.evaluate("lrm.routes")
    assert [r["energy"]["kwh"] for r in shown] == [r["energy_kwh"] for r in ours]
    assert [r["energy"]["socArrivalPct"] for r in shown] == [r["soc_arrival_pct"] for r in ours]
    caption = page.locator("#caption").inner_text()
    assert "for zoe-2022" in caption
    assert f"{ours[0]['soc_arrival_pct']:.1f} % on arrival" in caption
    assert shown[0]["summary"]["totalDistance"] == pytest.approx(ours[0]["distance_m"], abs=0.1)
    page.watch.assert_clean()


def test_an_osrm_error_is_shown_in_the_service_words(page, server):
    """An unknown profile is OSRM's 400 ``InvalidValue``; LRM reports only that the request
    failed, and the page shows the service's code and message instead."""
    page.goto(f"{server}/map/lrm?vehicle=no-such-car")
    page.wait_for_function("window.lrm && lrm.ready === true", timeout=ROUTE_TIMEOUT_MS)
    page.wait_for_function("lrm.error !== null && lrm.error.startsWith('InvalidValue')")
    caption = page.locator("#caption .error").inner_text()
    assert "No route: InvalidValue: unknown profile 'no-such-car'" in caption
    assert page.locator(".leaflet-routing-alt").count() == 0
    assert not page.watch.page_errors and not page.watch.outside
    assert page.watch.api_errors and all(e.startswith("400 ") for e in page.watch.api_errors)

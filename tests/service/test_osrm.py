"""``GET /route/v1/{profile}/{coordinates}``: the OSRM v5 route service with energy (issue
22, item 1), called by a third-party OSRM client, routingpy's ``OSRM``, unmodified, over
HTTP against a real ``ecoroute serve``.

Expected facts and their sources:

* OSRM's answer shape (its HTTP API documentation): ``code: "Ok"``, ``routes[]`` with
  ``distance``, ``duration``, ``weight``, ``weight_name``, ``geometry`` and ``legs[]``,
  ``waypoints[]`` with ``location`` and ``distance``; errors ``{"code", "message"}`` with
  HTTP 400 (OSRM answers NoRoute and NoSegment with 400 too);
* the same trip through ``POST /route`` gives the same routes: ``weight`` is its
  ``energy_kwh`` (``weight_name: "energy"``), ``distance`` and ``duration`` its
  ``distance_m`` and ``ttt_s``, and the decoded polyline its geometry to the precision
  of polyline encoding (1e-5° for ``polyline``, 1e-6° for ``polyline6``).
"""

from __future__ import annotations

import httpx
import polyline
import pytest
from routingpy import OSRM

A = (1.4913, 42.4636)  # Sant Julià de Lòria (lon, lat), the README's trip
B = (1.5960, 42.5440)  # the Encamp hillside


def test_routingpy_gets_our_routes(andorra_server):
    client = OSRM(base_url=andorra_server.url)
    d = client.directions(locations=[list(A), list(B)], profile="driving", alternatives=True,
                          geometries="polyline6", overview="full")  # fmt: skip
    raw = d.raw
    assert raw["code"] == "Ok" and len(raw["routes"]) >= 2
    first = next(iter(d))  # one Direction per route, routingpy's own parse (whole m and s)
    assert first.distance == int(raw["routes"][0]["distance"])
    assert first.duration == int(raw["routes"][0]["duration"])
    assert first.geometry[0] == pytest.approx(list(raw["waypoints"][0]["location"]), abs=2e-6)
    ours = httpx.post(andorra_server.url + "/route", json={
        "origin": {"lon": A[0], "lat": A[1]}, "destination": {"lon": B[0], "lat": B[1]},
        "k": len(raw["routes"])}).json()  # fmt: skip
    for o, r in zip(raw["routes"], ours["routes"], strict=True):
        assert o["weight_name"] == "energy" and o["weight"] == r["energy_kwh"]
        assert o["distance"] == r["distance_m"] and o["duration"] == r["ttt_s"]
        assert o["energy_full_kwh"] == r["energy_full_kwh"] and o["eco"] == r["eco"]
        assert len(o["legs"]) == 1 and o["legs"][0]["weight"] == o["weight"]
        line = polyline.decode(o["geometry"], 6)
        coords = r["geometry"]["coordinates"]
        assert len(line) == len(coords)
        assert all(abs(la - c[1]) <= 1.1e-6 and abs(lo - c[0]) <= 1.1e-6
                   for (la, lo), c in zip(line, coords, strict=True))  # fmt: skip
    snapped = raw["waypoints"][1]
    assert snapped["distance"] == ours["snap"]["destination"]["distance_m"] > 300


def test_options_geometries_and_legs(andorra_server):
    url = f"{andorra_server.url}/route/v1/zoe-2022/{A[0]},{A[1]};1.5218,42.5063;{B[0]},{B[1]}"
    r = httpx.get(url, params={"geometries": "geojson", "overview": "simplified",
                               "signals": "red", "soc_start_pct": 80})  # fmt: skip
    assert r.status_code == 200, r.text
    body = r.json()
    (route,) = body["routes"]  # alternatives only between two coordinates, as OSRM
    assert len(route["legs"]) == 2 and len(body["waypoints"]) == 3
    assert route["geometry"]["type"] == "LineString"
    assert route["distance"] == pytest.approx(
        sum(leg["distance"] for leg in route["legs"]), abs=0.2
    )
    short = httpx.get(url, params={"overview": "false"}).json()["routes"][0]
    assert "geometry" not in short


@pytest.mark.parametrize(
    ("path", "params", "code"),
    [
        (f"/route/v1/driving/{A[0]},{A[1]}", {}, "InvalidUrl"),  # one coordinate
        ("/route/v1/driving/" + ";".join([f"{A[0]},{A[1]}"] * 26), {}, "TooBig"),  # > 25
        (f"/route/v1/driving/{A[0]},{A[1]};x,y", {}, "InvalidUrl"),
        (f"/route/v1/driving/{A[0]},{A[1]};1.5,95", {}, "InvalidValue"),
        (f"/route/v1/tesla/{A[0]},{A[1]};{B[0]},{B[1]}", {}, "InvalidValue"),
        (f"/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}", {"geometries": "wkt"}, "InvalidOptions"),
        (f"/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}", {"max_accel": "99"}, "InvalidOptions"),
        (f"/route/v1/driving/{A[0]},{A[1]};2.3522,48.8566", {}, "NoSegment"),  # Paris
        (f"/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}", {"bogus": "1"}, "InvalidOptions"),
    ],
)  # fmt: skip
def test_errors_have_osrms_codes_and_status(andorra_server, path, params, code):
    r = httpx.get(andorra_server.url + path, params=params)
    assert r.status_code == 400, r.text
    assert r.json()["code"] == code and r.json()["message"]


def test_gpx_export_reads_back_with_gpxpy(andorra_server):
    """``format=gpx``: the eco route's track, each point with its height (the README trip
    climbs from ~916 m at Sant Julià to ~1 397 m), and the snapped ends as waypoints;
    gpxpy reads it back (coordinates to the 1e-6° both answers round to, two roundings
    apart at most)."""
    import gpxpy

    url = f"{andorra_server.url}/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}"
    r = httpx.get(url, params={"format": "gpx"})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("application/gpx+xml")
    gpx = gpxpy.parse(r.text)
    (track,) = gpx.tracks
    points = [p for seg in track.segments for p in seg.points]
    full = httpx.get(url, params={"overview": "full", "geometries": "geojson"}).json()
    coords = full["routes"][0]["geometry"]["coordinates"]
    assert len(points) == len(coords)
    assert all(abs(p.longitude - c[0]) <= 2e-6 and abs(p.latitude - c[1]) <= 2e-6
               for p, c in zip(points, coords, strict=True))  # fmt: skip
    assert 890 < points[0].elevation < 940 and 1380 < points[-1].elevation < 1430
    assert [w.name for w in gpx.waypoints] == ["start", "end"]
    end = full["waypoints"][1]["location"]
    assert (gpx.waypoints[1].longitude, gpx.waypoints[1].latitude) == pytest.approx(end, abs=2e-6)
    assert track.length_2d() == pytest.approx(full["routes"][0]["distance"], rel=0.01)


def test_geojson_export_is_a_feature_collection(andorra_server):
    """``format=geojson``: every route a LineString Feature with its figures, in rank
    order and equal to the JSON answer's, and the snapped ends as Point Features."""
    url = f"{andorra_server.url}/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}"
    r = httpx.get(url, params={"format": "geojson", "alternatives": "true"})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("application/geo+json")
    fc = r.json()
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    points = [f for f in fc["features"] if f["geometry"]["type"] == "Point"]
    plain = httpx.get(url, params={"alternatives": "true", "overview": "full",
                                   "geometries": "geojson"}).json()  # fmt: skip
    assert [f["properties"]["rank"] for f in lines] == list(range(1, len(plain["routes"]) + 1))
    for f, route in zip(lines, plain["routes"], strict=True):
        assert f["geometry"] == route["geometry"]
        assert f["properties"]["energy_kwh"] == route["energy_kwh"] == route["weight"]
    assert [p["properties"]["waypoint"] for p in points] == ["start", "end"]
    assert points[1]["geometry"]["coordinates"] == plain["waypoints"][1]["location"]


def test_routingpy_asks_for_steps_and_annotations(andorra_server):
    """routingpy sends OSRM's ``steps=true`` and ``annotations=true``; the raw answer has
    the steps (depart first, arrive last) and per-segment annotations."""
    d = OSRM(base_url=andorra_server.url).directions(locations=[list(A), list(B)], steps=True,
                                             annotations=True, overview="full")  # fmt: skip
    leg = d.raw["routes"][0]["legs"][0]
    assert leg["steps"][0]["maneuver"]["type"] == "depart"
    assert leg["steps"][-1]["maneuver"]["type"] == "arrive"
    assert len(leg["annotation"]["duration"]) == len(d.geometry) - 1

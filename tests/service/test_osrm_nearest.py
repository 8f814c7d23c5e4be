"""``GET /nearest/v1`` and OSRM's answers for services this server does not have.

Expected facts and their sources:

* OSRM's nearest service (its HTTP API documentation): ``code: "Ok"`` and
  ``waypoints[]``, nearest first, each with ``location`` ([lon, lat]), ``distance`` (m),
  ``name`` and ``nodes`` (the OSM ids of the road segment's ends); ``number`` (default
  1) of them;
* the nearest road is where ``POST /route`` snaps the same point (one snapping rule);
* its distance is the least distance from the point to any road geometry, which a brute
  force over every straight piece of the region's edges gives (local equirectangular
  metres, as accurate as a metre over a few hundred metres);
* OSRM answers a service it does not know with ``InvalidService`` and a version it does
  not know with ``InvalidVersion``, HTTP 400.
"""

from __future__ import annotations

import numpy as np
import pytest

B = (1.5960, 42.5440)  # the Encamp hillside: 337 m from the CG-2 (README)
EARTH_RADIUS_M = 6_371_008.8


def _brute_force_m(region, lon: float, lat: float) -> float:
    """Least distance (m) from the point to any piece of any road edge's geometry."""
    kx = np.radians(1.0) * EARTH_RADIUS_M * np.cos(np.radians(lat))
    ky = np.radians(1.0) * EARTH_RADIUS_M
    x = (np.asarray(region.geom_lon) - lon) * kx
    y = (np.asarray(region.geom_lat) - lat) * ky
    ptr = np.asarray(region.geom_ptr[: region.n_road_edges + 1])
    last = np.zeros(x.size, dtype=bool)
    last[ptr[1:] - 1] = True  # a piece joins two points of one edge
    a = np.flatnonzero(~last[:-1])
    x0, y0, x1, y1 = x[a], y[a], x[a + 1], y[a + 1]
    dx, dy = x1 - x0, y1 - y0
    seg2 = dx * dx + dy * dy
    t = np.clip(np.divide(-(x0 * dx + y0 * dy), seg2, out=np.zeros_like(seg2), where=seg2 > 0),
                0.0, 1.0)  # fmt: skip
    return float(np.hypot(x0 + t * dx, y0 + t * dy).min())


def test_nearest_is_where_a_route_snaps(andorra_client, andorra):
    body = andorra_client.get(f"/nearest/v1/driving/{B[0]},{B[1]}").json()
    assert body["code"] == "Ok"
    (w,) = body["waypoints"]
    route = andorra_client.post("/route", json={
        "origin": {"lon": 1.4913, "lat": 42.4636}, "destination": {"lon": B[0], "lat": B[1]},
        "k": 1}).json()  # fmt: skip
    snap = route["snap"]["destination"]
    assert w["location"] == [snap["lon"], snap["lat"]]
    assert w["distance"] == snap["distance_m"]
    assert w["distance"] == pytest.approx(_brute_force_m(andorra, *B), abs=0.5)
    assert w["name"] == "CG-2"
    ids = set(np.asarray(andorra.node_osmid).tolist())
    assert set(w["nodes"]) <= ids and len(set(w["nodes"])) == 2


def test_number_gives_the_nearest_roads_in_order(andorra_client, andorra):
    point = (1.5218, 42.5063)  # Andorra la Vella, many streets around
    body = andorra_client.get(f"/nearest/v1/car/{point[0]},{point[1]}", params={"number": 5})
    ws = body.json()["waypoints"]
    assert len(ws) == 5
    d = [w["distance"] for w in ws]
    assert d == sorted(d) and d[0] == pytest.approx(_brute_force_m(andorra, *point), abs=0.5)
    roads = [frozenset(w["nodes"]) for w in ws]
    assert len(set(roads)) == 5  # an edge and its reverse are one road


@pytest.mark.parametrize(
    ("path", "code"),
    [
        ("/nearest/v1/driving/1.5,42.5;1.6,42.5", "TooBig"),
        ("/nearest/v1/driving/1.5960,42.5440?number=0", "InvalidOptions"),
        ("/nearest/v1/driving/1.5960,42.5440?number=many", "InvalidOptions"),
        ("/nearest/v1/driving/2.3522,48.8566", "NoSegment"),  # Paris
        ("/nearest/v1/tesla/1.5960,42.5440", "InvalidValue"),
        ("/nearest/v1/driving/x,y", "InvalidUrl"),
        ("/trip/v1/driving/1.5,42.5;1.6,42.5", "InvalidService"),
        ("/match/v1/driving/1.5,42.5;1.6,42.5", "InvalidService"),
        ("/isochrone/v1/driving/1.5,42.5", "InvalidService"),
        ("/route/v2/driving/1.5,42.5;1.6,42.5", "InvalidVersion"),
    ],
)
def test_osrm_errors(andorra_client, path, code):
    r = andorra_client.get(path)
    assert r.status_code == 400, r.text
    assert r.json()["code"] == code and r.json()["message"]


def test_other_paths_are_not_taken_for_osrm_services(andorra_client):
    """The OSRM fallback answers only what no other route matched."""
    assert andorra_client.get("/static/vendor/leaflet.js").status_code == 200
    assert andorra_client.get("/static/vendor/images/layers.png").status_code == 200


def test_skip_waypoints_leaves_them_out(andorra_client):
    """OSRM's ``skip_waypoints=true``: the route answer without ``waypoints``, the table's
    without ``sources`` and ``destinations``; the rest unchanged."""
    coords = "1.4913,42.4636;1.5960,42.5440"
    for service, keys in (("route", {"waypoints"}), ("table", {"sources", "destinations"})):
        full = andorra_client.get(f"/{service}/v1/driving/{coords}").json()
        lean = andorra_client.get(f"/{service}/v1/driving/{coords}",
                                  params={"skip_waypoints": "true"}).json()  # fmt: skip
        assert keys <= set(full) and not keys & set(lean)
        assert {k: v for k, v in full.items() if k not in keys} == lean

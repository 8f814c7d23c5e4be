"""``GET /table/v1/{profile}/{coordinates}``: the OSRM v5 table service with energy (issue
22, item 3), and routingpy's ``OSRM.matrix``, unmodified, against a real ``ecoroute serve``.

Expected facts and their sources:

* OSRM's table answer (its HTTP API documentation): ``code: "Ok"``, ``durations`` (s)
  and ``distances`` (m) as rows per source, ``sources`` and ``destinations`` waypoints
  with ``location``, ``distance`` and ``name``; 0 on a point to itself; errors
  ``{"code", "message"}`` with HTTP 400, ``TooBig`` beyond the maximum table size;
* each cell is the eco route ``GET /route/v1`` returns between the two points (its
  ``weight`` in kWh, ``duration``, ``distance``): re-synthesized cells are the same route
  priced the same way, so they agree to the answer's rounding on these README points
  (the issue asks for 0.5 %);
* the additive cells (``resynthesize=false``) are the search's own figures: within the
  additive model's error of the route's (docs/routing.md: a few % at most here).
"""

from __future__ import annotations

import httpx
import pytest
from routingpy import OSRM

A = (1.4913, 42.4636)  # Sant Julià de Lòria (lon, lat), the README's trip
B = (1.5960, 42.5440)  # the Encamp hillside
C = (1.5218, 42.5063)  # Andorra la Vella
POINTS = [A, B, C]
COORDS = ";".join(f"{lon},{lat}" for lon, lat in POINTS)


def _table(client, params=None, coords=COORDS, profile="driving"):
    return client.get(f"/table/v1/{profile}/{coords}", params=params or {})


def test_table_shape(andorra_client):
    r = _table(andorra_client, {"annotations": "duration,distance,energy"})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["code"] == "Ok" and body["weight_name"] == "energy" and body["resynthesized"]
    for key in ("durations", "distances", "energies"):
        assert len(body[key]) == 3 and all(len(row) == 3 for row in body[key])
        assert [body[key][i][i] for i in range(3)] == [0.0, 0.0, 0.0]
    assert body["durations"][0][1] > 600 and body["distances"][0][1] > 10_000
    assert body["energies"][0][1] > 0 > body["energies"][1][0]  # the climb, and back down
    assert len(body["sources"]) == len(body["destinations"]) == 3
    w = body["sources"][1]
    assert set(w) == {"location", "distance", "name"} and w["distance"] > 300


def test_sources_destinations_and_default_annotation(andorra_client):
    body = _table(andorra_client, {"sources": "2", "destinations": "0;1"}).json()
    assert set(body) >= {"durations", "sources", "destinations"}
    assert "distances" not in body and "energies" not in body  # OSRM's default: duration
    full = _table(andorra_client).json()
    assert body["durations"] == [[full["durations"][2][0], full["durations"][2][1]]]
    assert body["sources"] == [full["sources"][2]]


@pytest.mark.parametrize(("i", "j"), [(0, 1), (1, 0), (2, 1), (0, 2)])
def test_cells_agree_with_route_v1(andorra_client, i, j):
    """Each cell against /route/v1's first route between the two points (module
    docstring): within 0.5 %, and here equal to the answers' rounding."""
    body = _table(andorra_client, {"annotations": "duration,distance,energy"}).json()
    (a, b) = POINTS[i], POINTS[j]
    route = andorra_client.get(f"/route/v1/driving/{a[0]},{a[1]};{b[0]},{b[1]}").json()
    eco = route["routes"][0]
    assert body["energies"][i][j] == pytest.approx(eco["weight"], rel=0.005, abs=0.0015)
    assert body["durations"][i][j] == pytest.approx(eco["duration"], rel=0.005)
    assert body["distances"][i][j] == pytest.approx(eco["distance"], rel=0.005)
    assert abs(body["energies"][i][j] - eco["weight"]) <= 0.001  # kWh, rounded to the Wh
    assert abs(body["durations"][i][j] - eco["duration"]) <= 0.1


def test_candidates_mode_is_the_eco_route(andorra_client):
    """``resynthesize=candidates``: /route/v1's k = 1 ranking per cell, so its first
    route's figures to the answers' rounding."""
    params = {"annotations": "duration,distance,energy", "resynthesize": "candidates"}
    body = _table(andorra_client, params).json()
    assert body["resynthesized"] is True and body["candidates_ranked"] is True
    route = andorra_client.get(f"/route/v1/driving/{B[0]},{B[1]};{C[0]},{C[1]}").json()
    eco = route["routes"][0]
    assert abs(body["energies"][1][2] - eco["weight"]) <= 0.001
    assert abs(body["durations"][1][2] - eco["duration"]) <= 0.1
    assert abs(body["distances"][1][2] - eco["distance"]) <= 0.1


def test_auto_ranks_small_tables_and_resynthesizes_large_ones(andorra_client):
    """``auto`` by the table's driving in all (app/api/osrm_table.py): this 3 × 3 table
    (about 6 000 s) ranks the candidates; ``true`` re-synthesizes the eco paths only."""
    from app.api.osrm_table import AUTO_CANDIDATES_MAX_S, AUTO_RESYNTHESIS_MAX_S, chosen_mode

    auto = _table(andorra_client).json()
    assert auto["resynthesized"] is True and auto["candidates_ranked"] is True
    own = _table(andorra_client, {"resynthesize": "true"}).json()
    assert own["resynthesized"] is True and own["candidates_ranked"] is False
    assert chosen_mode("auto", AUTO_CANDIDATES_MAX_S) == "candidates"
    assert chosen_mode("auto", AUTO_CANDIDATES_MAX_S * 1.01) == "true"
    assert chosen_mode("auto", AUTO_RESYNTHESIS_MAX_S * 1.01) == "false"
    assert chosen_mode("false", 1.0) == "false"


def test_additive_cells_are_close(andorra_client):
    """``resynthesize=false``: the search's additive figures, within 5 % of the
    re-synthesized ones here (docs/table.md gives their distribution)."""
    params = {"annotations": "duration,distance,energy"}
    exact = _table(andorra_client, params).json()
    fast = _table(andorra_client, {**params, "resynthesize": "false"}).json()
    assert fast["resynthesized"] is False and fast["candidates_ranked"] is False
    for i in range(3):
        for j in range(3):
            if i != j:
                assert fast["durations"][i][j] == pytest.approx(exact["durations"][i][j], rel=0.05)
                assert fast["distances"][i][j] == pytest.approx(exact["distances"][i][j], rel=1e-3)
                assert fast["energies"][i][j] == pytest.approx(
                    exact["energies"][i][j], rel=0.05, abs=0.05
                )


def test_driver_options_change_the_table(andorra_client):
    params = {"annotations": "energy", "sources": "0", "destinations": "1"}
    calm = _table(andorra_client, {**params, "max_accel": "1.0"}).json()["energies"][0][0]
    brisk = _table(andorra_client, {**params, "max_accel": "4.0"}).json()["energies"][0][0]
    zoe = _table(andorra_client, params, profile="zoe-2022").json()["energies"][0][0]
    leaf = _table(andorra_client, params).json()["energies"][0][0]
    assert calm != brisk and zoe != leaf


MANY = ";".join(["1.5,42.5"] * 101)


@pytest.mark.parametrize(
    ("coords", "params", "code", "words"),
    [
        (f"{A[0]},{A[1]}", {}, "InvalidUrl", "expected 2 to 100"),  # one coordinate
        (f"{A[0]},{A[1]};x,y", {}, "InvalidUrl", "not lon,lat"),
        (f"{A[0]},{A[1]};;{B[0]},{B[1]}", {}, "InvalidUrl", "not lon,lat"),
        (f"{A[0]},{A[1]};1.5,95", {}, "InvalidValue", "outside"),
        (MANY, {}, "TooBig", "at most 100"),
        (COORDS, {"sources": "3"}, "InvalidOptions", "out of range"),
        (COORDS, {"destinations": "0;7"}, "InvalidOptions", "out of range"),
        (COORDS, {"sources": "0,1"}, "InvalidOptions", "indices separated by ';'"),
        (COORDS, {"sources": "-1"}, "InvalidOptions", "indices separated by ';'"),
        (COORDS, {"annotations": "speed"}, "InvalidOptions", "annotations"),
        (COORDS, {"fallback_speed": "10"}, "InvalidOptions", "fallback_speed"),
        (COORDS, {"scale_factor": "2"}, "InvalidOptions", "scale_factor"),
        (COORDS, {"max_accel": "99"}, "InvalidOptions", "max_accel"),
        (COORDS, {"resynthesize": "maybe"}, "InvalidOptions", "resynthesize"),
        (COORDS, {"bogus": "1"}, "InvalidOptions", "bogus"),
        (COORDS, {"region": "mars"}, "InvalidOptions", "mars"),
        (f"{A[0]},{A[1]};2.3522,48.8566", {}, "NoSegment", "not all inside"),  # Paris
    ],
)  # fmt: skip
def test_bad_input_gets_osrms_codes(andorra_client, coords, params, code, words):
    r = _table(andorra_client, params, coords)
    assert r.status_code == 400, r.text
    assert r.json()["code"] == code and words in r.json()["message"]


def test_unknown_profile(andorra_client):
    r = _table(andorra_client, profile="tesla")
    assert r.status_code == 400 and r.json()["code"] == "InvalidValue"
    assert "unknown profile 'tesla'" in r.json()["message"]


def test_in_the_openapi(andorra_client):
    spec = andorra_client.get("/openapi.json").json()
    op = spec["paths"]["/table/v1/{profile}/{coordinates}"]["get"]
    names = {p["name"] for p in op["parameters"]}
    assert {"sources", "destinations", "annotations", "resynthesize"} <= names


def test_routingpy_matrix(andorra_server):
    """routingpy's own parse of our answer (its Matrix: durations and distances rows)."""
    client = OSRM(base_url=andorra_server.url)
    m = client.matrix(locations=[list(p) for p in POINTS], profile="driving",
                      sources=[0, 2], destinations=[1, 2])  # fmt: skip
    assert m.raw["code"] == "Ok"
    assert len(m.durations) == 2 and len(m.durations[0]) == 2 and m.durations[1][1] == 0.0
    assert len(m.distances) == 2 and m.distances[0][0] > 10_000
    route = httpx.get(f"{andorra_server.url}/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}").json()
    assert m.durations[0][0] == pytest.approx(route["routes"][0]["duration"], rel=0.005)
    energy = client.matrix(locations=[list(p) for p in POINTS], annotations=["energy"]).raw
    assert energy["energies"][0][1] == pytest.approx(route["routes"][0]["weight"], rel=0.005)

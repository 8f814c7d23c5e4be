"""Eco routing on the real Andorra, Monaco and Helsinki graphs, through the HTTP contract.

Expected facts and their sources:

* optimality: against brute force (every simple path of a local subgraph,
  each evaluated by ``POST /route/evaluate``), the eco route is the least-energy
  path (issue 5 target: worse by > 0.5 % on under 2 % of pairs);
* no negative cycles although many arcs are negative: the run-speed weights are
  checked and the edges of any negative cycle lowered to their sustainable speeds
  (a real closed profile's predictive energy is at least its road load, docs/model.md
  §5), and reweight() verifies the result; most edges keep their run speeds;
* ``expected`` signals are the p_red blend of all-red and all-green (docs/model.md §5);
* a red signal costs its 25 s dwell (thesis §2.8) plus the stop's braking and launch.
"""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.energy import load_vehicle
from app.graph import STOP_SIGNAL
from app.main import create_app
from app.routing.path_plan import dwell_table
from app.routing.router import RegionRouter, RouteOptions
from app.routing.search import negative_cycles
from app.routing.weights import find_chains, sustainable_speeds
from app.settings import Settings
from app.synthesis import DriverModel


@pytest.fixture(scope="module")
def client(andorra, monaco, helsinki):
    app = create_app(Settings())
    app.state.regions = {"andorra": andorra, "monaco": monaco, "helsinki": helsinki}
    with TestClient(app) as c:
        yield c


def _point(region, node):
    return {"lat": float(region.node_lat[node]), "lon": float(region.node_lon[node])}


def _digraph(region):
    g = nx.DiGraph()
    g.add_edges_from(zip(region.edge_u.tolist(), region.edge_v.tolist(), strict=True))
    return g


@pytest.mark.parametrize("name", ["monaco", "andorra"])
def test_eco_route_matches_brute_force(client, request, name):
    region = request.getfixturevalue(name)
    g = _digraph(region)
    rng = np.random.default_rng(11)
    ids = region.node_osmid
    rel_gaps = []
    multi = 0
    while len(rel_gaps) < 12:
        a = int(rng.integers(region.n_nodes))
        hops = nx.single_source_shortest_path_length(g, a, cutoff=8)
        far = [n for n, d in hops.items() if d >= 4]
        if not far:
            continue
        b = int(rng.choice(far))
        sub = g.subgraph(list(nx.single_source_shortest_path_length(g, a, cutoff=9)))
        paths = list(itertools.islice(nx.all_simple_paths(sub, a, b, cutoff=10), 150))
        multi += len(paths) > 1
        body = {
            "origin": _point(region, a),
            "destination": _point(region, b),
            "signals": "red",
            "region": name,
        }
        eco = client.post("/route", json=body).json()["routes"][0]
        assert eco["eco"]
        mine = client.post(
            "/route/evaluate", json={"nodes": eco["nodes"], "signals": "red", "region": name}
        ).json()
        best = min(
            client.post(
                "/route/evaluate",
                json={"nodes": [int(ids[x]) for x in p], "signals": "red", "region": name},
            ).json()["energy_kwh"]
            for p in paths
        )
        rel_gaps.append((mine["energy_kwh"] - best) / max(abs(best), 0.1))
    gaps = np.array(rel_gaps)
    assert multi >= 6, "too few pairs with a choice of path to test anything"
    # (A negative gap is fine: the eco route may lie outside the enumerated local paths.)
    assert np.count_nonzero(gaps > 0.005) <= 1, gaps
    assert gaps.max() < 0.02, gaps


@pytest.mark.parametrize("name", ["andorra", "monaco", "helsinki"])
@pytest.mark.parametrize("signals", ["red", "green", "expected"])
def test_weights_have_negative_arcs_but_no_negative_cycle(request, name, signals):
    region = request.getfixturevalue(name)
    rr = RegionRouter(region)
    bundle = rr.weights(load_vehicle("leaf-2013"), RouteOptions(signals=signals))
    # reweight() raises NegativeCycleError otherwise; every reduced weight is >= 0.
    assert np.all(bundle.energy.reduced >= 0)
    assert negative_cycles(rr.graph, bundle.energy.weights) == []
    # A check, not a proof: most edges whose worst-case sustainable speed is below
    # their limit cruise faster (red: Monaco 152 of 176, Andorra 2013 812 of 969, Helsinki
    # 242 of 290); only those on a negative cycle fell back (Monaco 14, Andorra 2013 63).
    r = rr.region
    stops = dwell_table(signals != "green")[0][r.edge_end_stop].copy()
    stops[r.turn_from_edge[rr.turn_ids][r.turn_uturn[rr.turn_ids]]] = True
    v_safe = sustainable_speeds(r, rr.turn_ids, stops, DriverModel(2.5),
                                find_chains(r, rr.turn_ids, stops))  # fmt: skip
    v = bundle.weights.cruise_speed_mps
    lowered = v_safe < r.edge_speed_kph / 3.6 - 1e-6
    assert np.count_nonzero(v > v_safe + 1e-6) > 0.5 * np.count_nonzero(lowered)
    assert np.all(v >= v_safe - 1e-9)
    if region.has_elevation:
        assert bundle.energy.n_negative > 100  # downhill and braking regenerate
    assert np.all(bundle.time.weights > 0)


def test_route_contract_and_flags(client, andorra):
    # The README's example: three routes on the 2021 Andorra (one from Andorra la Vella).
    body = {
        "origin": {"lat": 42.4636, "lon": 1.4913},
        "destination": {"lat": 42.5440, "lon": 1.5960},
        "vehicle": "leaf-2013",
        "max_accel": 2.5,
        "signals": "expected",
        "p_red": 0.5,
        "k": 3,
    }
    resp = client.post("/route", json=body)
    assert resp.status_code == 200, resp.text
    data = resp.json()
    assert data["region"] == "andorra"
    for key in ("routes", "eco_saving_pct", "time_penalty_pct", "snap"):
        assert key in data
    routes = data["routes"]
    assert 1 <= len(routes) <= 3
    keys = {
        "rank",
        "energy_kwh",
        "energy_full_kwh",
        "tractive_kwh",
        "ttt_s",
        "distance_m",
        "stops",
        "eco",
        "fastest",
        "pareto",
        "nodes",
        "geometry",
    }
    for r in routes:
        assert keys <= set(r)
        assert r["geometry"]["type"] == "LineString"
        assert len(r["geometry"]["coordinates"]) >= 2
        assert set(r["stops"]) >= {"signal", "stop", "give_way", "roundabout"}
    energies = [r["energy_kwh"] for r in routes]
    assert energies == sorted(energies)
    assert [r["rank"] for r in routes] == list(range(1, len(routes) + 1))
    assert routes[0]["eco"] and sum(r["eco"] for r in routes) == 1
    assert sum(r["fastest"] for r in routes) == 1
    fastest = next(r for r in routes if r["fastest"])
    assert fastest["ttt_s"] == min(r["ttt_s"] for r in routes)
    assert routes[0]["pareto"] and fastest["pareto"]
    assert data["time_penalty_pct"] >= 0 and data["eco_saving_pct"] >= 0
    assert data["snap"]["origin"]["distance_m"] < 50
    # Routes are distinct.
    assert len({tuple(r["nodes"]) for r in routes}) == len(routes)


def test_profile_flag_adds_samples(client):
    body = {
        "origin": {"lat": 43.7384, "lon": 7.4246},
        "destination": {"lat": 43.7312, "lon": 7.4197},
        "k": 1,
        "profile": True,
        "signals": "red",
    }
    route = client.post("/route", json=body).json()["routes"][0]
    prof = route["profile"]
    assert set(prof) == {"t_s", "x_m", "v_mps", "a_mps2", "grade"}
    # The totals are the profile's ends, rounded to 0.1 s and 0.1 m (app/api/routes.py).
    assert prof["t_s"][-1] == pytest.approx(route["ttt_s"], abs=0.05 + 1e-9)
    assert prof["x_m"][-1] == pytest.approx(route["distance_m"], abs=0.05 + 1e-9)


def _signal_path(helsinki, min_signals=2):
    """A path of Helsinki nodes through at least ``min_signals`` traffic signals."""
    g = _digraph(helsinki)
    sig_edges = np.flatnonzero(helsinki.edge_end_stop == STOP_SIGNAL)
    for a in helsinki.edge_u[sig_edges].tolist():
        for _b, path in nx.single_source_shortest_path(g, a, cutoff=12).items():
            e = [
                int(np.flatnonzero((helsinki.edge_u == x) & (helsinki.edge_v == y))[0])
                for x, y in itertools.pairwise(path)
            ]
            n_sig = int(np.count_nonzero(helsinki.edge_end_stop[e[:-1]] == STOP_SIGNAL))
            if n_sig >= min_signals:
                return [int(helsinki.node_osmid[x]) for x in path], n_sig
    raise AssertionError("no signalised path found")


def test_expected_signals_blend_red_and_green(client, helsinki):
    nodes, n_sig = _signal_path(helsinki)
    out = {}
    for mode in ("red", "green", "expected"):
        out[mode] = client.post(
            "/route/evaluate", json={"nodes": nodes, "signals": mode, "p_red": 0.3}
        ).json()
    assert out["red"]["stops"]["signal"] == n_sig
    for key in ("energy_kwh", "energy_full_kwh", "ttt_s"):
        blend = 0.3 * out["red"][key] + 0.7 * out["green"][key]
        # Each figure is rounded (kWh to 1e-3, s to 0.1; app/api/routes.py): a unit apart.
        assert out["expected"][key] == pytest.approx(blend, abs=1e-3 if "kwh" in key else 0.1)
    # Each red signal adds its 25 s dwell plus the extra time of braking and relaunching.
    assert out["red"]["ttt_s"] - out["green"]["ttt_s"] > 25.0 * n_sig
    assert out["red"]["energy_kwh"] > out["green"]["energy_kwh"]


def test_route_errors_are_4xx_naming_the_field(client):
    far = {"origin": {"lat": 48.85, "lon": 2.35}, "destination": {"lat": 42.54, "lon": 1.59}}
    resp = client.post("/route", json=far)
    assert resp.status_code == 404
    assert resp.json()["detail"][0]["loc"] == ["body", "origin"]
    # Inside Andorra's bbox but on a mountainside far from any road.
    remote = {
        "origin": {"lat": 42.47, "lon": 1.45},
        "destination": {"lat": 42.5440, "lon": 1.5960},
        "max_snap_m": 100,
    }
    resp = client.post("/route", json=remote)
    assert resp.status_code == 404, resp.text
    assert "snapping limit" in resp.json()["detail"][0]["msg"]
    good = {
        "origin": {"lat": 42.5063, "lon": 1.5218},
        "destination": {"lat": 42.5440, "lon": 1.5960},
    }
    for patch, field in (
        ({"vehicle": "tesla"}, "vehicle"),
        ({"k": 0}, "k"),
        ({"k": 11}, "k"),
        ({"signals": "amber"}, "signals"),
        ({"p_red": 1.5}, "p_red"),
        ({"max_accel": 9}, "max_accel"),
        ({"region": "atlantis"}, "region"),
        ({"origin": {"lat": 95, "lon": 1.5}}, "origin"),
    ):
        resp = client.post("/route", json={**good, **patch})
        assert resp.status_code in (404, 422), (patch, resp.text)
        assert field in resp.json()["detail"][0]["loc"], (patch, resp.json())


def test_evaluate_errors(client, monaco):
    resp = client.post("/route/evaluate", json={"nodes": [1, 2]})
    assert resp.status_code == 404 and resp.json()["detail"][0]["loc"] == ["body", "nodes"]
    a, b = int(monaco.node_osmid[0]), int(monaco.node_osmid[-1])
    resp = client.post("/route/evaluate", json={"nodes": [a, b], "region": "monaco"})
    assert resp.status_code == 404 and "no edge joins" in resp.json()["detail"][0]["msg"]
    assert client.post("/route/evaluate", json={"nodes": [a]}).status_code == 422


def test_edge_energy_endpoint(client, monaco):
    e = int(np.argmax(monaco.edge_length_m))
    u, v = int(monaco.node_osmid[monaco.edge_u[e]]), int(monaco.node_osmid[monaco.edge_v[e]])
    resp = client.get(f"/edges/{u}/{v}/energy", params={"region": "monaco", "vehicle": "zoe-2022"})
    assert resp.status_code == 200, resp.text
    data = resp.json()
    for key in (
        "u",
        "v",
        "key",
        "length_m",
        "speed_kph",
        "grade",
        "end_stop",
        "energy_kwh",
        "time_s",
        "turns",
    ):
        assert key in data
    assert data["length_m"] == pytest.approx(float(monaco.edge_length_m[e]))
    # A long edge cruises at its limit: time = length / limit.
    assert data["time_s"] == pytest.approx(data["length_m"] / (data["speed_kph"] / 3.6))
    assert data["turns"] and all(
        {"to", "extra_energy_kwh", "extra_time_s"} <= set(t) for t in data["turns"]
    )
    assert client.get(f"/edges/{u}/{u}/energy", params={"region": "monaco"}).status_code == 404
    assert client.get(f"/edges/{u}/{v}/energy", params={"region": "nowhere"}).status_code == 404
    resp = client.get(f"/edges/{u}/{v}/energy", params={"region": "monaco", "signals": "blue"})
    assert resp.status_code == 422


def test_edges_geojson_with_vehicle_has_energy(client):
    params = {"region": "monaco", "bbox": "7.41,43.72,7.43,43.74", "vehicle": "leaf-2013"}
    feats = client.get("/edges", params=params).json()["features"]
    assert feats and all({"energy_kwh", "time_s"} <= set(f["properties"]) for f in feats)
    assert client.get("/edges", params={**params, "vehicle": "tesla"}).status_code == 422

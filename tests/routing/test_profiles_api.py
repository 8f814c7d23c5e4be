"""``POST /route/profiles``: the chart series of the routes ``POST /route`` returns.

Expected facts and their sources:

* the series end where the table's figures are: the last cumulative energies are the
  route's ``energy_kwh`` and ``energy_full_kwh`` and the last distance its
  ``distance_m`` (one signal case: both are sums of the same per-step terms);
* the path starts and ends at the snapped points of ``/route``'s ``snap``;
* the speed limit under each sample is one of the route's edges' limits, and the
  synthesized speed respects it (the Calibrated Hill Model cruises at or below it);
* the elevation starts at the DEM height of the start (between its first edge's end
  nodes' heights) and climbs by the profile's integrated grade: Sant Julià de Lòria
  (about 910 m) to the Encamp hillside (about 1,400 m).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.api.profiles import thin

BODY = {  # the README's trip: three routes even with every signal red
    "origin": {"lat": 42.4636, "lon": 1.4913},
    "destination": {"lat": 42.5440, "lon": 1.5960},
    "signals": "red",
    "k": 3,
}


@pytest.fixture(scope="module")
def both(andorra_client):
    routes = andorra_client.post("/route", json=BODY).json()
    profiles = andorra_client.post("/route/profiles", json={**BODY, "max_points": 800}).json()
    return routes, profiles


def test_series_end_at_the_tables_figures(both):
    routes, profiles = both
    assert len(profiles["routes"]) == len(routes["routes"]) >= 2
    for r, p in zip(routes["routes"], profiles["routes"], strict=True):
        assert p["rank"] == r["rank"] and p["signal_case"] == "red" and p["case_weight"] == 1
        # The table's figures are rounded (1 Wh, 0.1 m, 0.1 s, 1e-6 degrees; app/api/routes.py).
        assert p["energy_kwh"][-1] == pytest.approx(r["energy_kwh"], abs=5e-4 + 1e-9)
        # The router sums the full model over its batch sections (cruises sampled at their
        # ends only), the series over the joined profile's full grid: ~1e-8 apart here.
        assert p["energy_full_kwh"][-1] == pytest.approx(r["energy_full_kwh"], abs=5e-4 + 1e-6)
        assert p["x_m"][-1] == pytest.approx(r["distance_m"], abs=0.05 + 1e-9)
        assert p["t_s"][-1] == pytest.approx(r["ttt_s"], abs=0.05 + 1e-9)
        assert p["x_m"][0] == 0 and p["energy_kwh"][0] == 0 and p["energy_full_kwh"][0] == 0
        assert np.all(np.diff(p["x_m"]) >= 0) and np.all(np.diff(p["t_s"]) > 0)
        assert len(p["x_m"]) <= 800 + 2 * sum(r["stops"].values()) + 2 < p["samples"]
        start, end = r["geometry"]["coordinates"][0], r["geometry"]["coordinates"][-1]
        assert [p["lon"][0], p["lat"][0]] == pytest.approx(start, abs=5e-7 + 1e-9)
        assert [p["lon"][-1], p["lat"][-1]] == pytest.approx(end, abs=5e-7 + 1e-7)


def test_speed_limit_and_elevation(both, andorra):
    routes, profiles = both
    node = {int(o): i for i, o in enumerate(andorra.node_osmid)}
    for r, p in zip(routes["routes"], profiles["routes"], strict=True):
        ids = [node[n] for n in r["nodes"]]
        limits = set(np.round(andorra.edge_speed_kph, 6).tolist())
        assert set(np.round(p["limit_kph"], 6).tolist()) <= limits
        assert np.all(np.asarray(p["speed_kph"]) <= np.asarray(p["limit_kph"]) + 1e-6)
        assert max(p["speed_kph"]) > 50 and min(p["speed_kph"]) == 0
        first = sorted(andorra.node_elev_m[ids[:2]])
        assert first[0] - 1 <= p["elevation_m"][0] <= first[1] + 1
        assert 890 < p["elevation_m"][0] < 940 and 1380 < p["elevation_m"][-1] < 1430


def test_thinning_keeps_every_stop():
    # At rest: sample 0, samples 500-502 (a stop with dwell), 1003 (a touch) and 1504.
    v = np.concatenate([[0.0], np.linspace(1, 10, 499), np.zeros(3), np.linspace(1, 10, 500),
                        [0.0], np.linspace(1, 10, 500), [0.0]])  # fmt: skip
    idx = thin(v, 50)
    assert idx[0] == 0 and idx[-1] == len(v) - 1 and np.all(np.diff(idx) > 0)
    assert len(idx) <= 60
    assert {0, 500, 502, 1003, 1504} <= set(idx.tolist())
    assert np.array_equal(thin(v[:40], 50), np.arange(40))


@pytest.mark.parametrize(
    ("change", "status", "loc"),
    [
        ({"max_points": 10}, 422, ["body", "max_points"]),
        ({"destination": {"lat": 42.70, "lon": 1.40}, "region": "andorra"}, 404,
         ["body", "destination"]),
        ({"vehicle": "tesla-cybertruck"}, 422, ["body", "vehicle"]),
    ],
)  # fmt: skip
def test_bad_profile_requests(andorra_client, change, status, loc):
    resp = andorra_client.post("/route/profiles", json={**BODY, **change})
    assert resp.status_code == status
    assert resp.json()["detail"][0]["loc"] == loc

"""The ranking energy picks what the full model picks, on real routes (issue 11, item 2).

A bounded sample of ``python -m benchmarks predictive`` (benchmarks/bench_predictive.py,
docs/energy.md): seeded origin/destination pairs at mid-edge points on Andorra and Monaco,
``RegionRouter.route`` with k = 3, max_accel 2.5 m/s², signals expected; over the distinct
candidates of each answer, the least-``energy_kwh`` one (predictive + accessory) must be
within 0.5 % of the least ``energy_full_kwh`` (relative to max(|least|, 0.1 kWh)), and the
per-route error (predictive − full) / max(|full|, 0.25 kWh) small. Targets (issue 11):
≥ 95 % of pairs within 0.5 %, mean regret ≤ 0.3 %, median error within ±5 %, p90 ≤ 10 %;
on the benchmark's 25 fresh pairs per region the loss form meets them for every vehicle.
The thesis's form (the baseline) fails them on these hills: its η_cruise(v), fitted on
level road, over-charges climbs (benchmark, seed 2: Leaf Andorra 2013 median error ≈ +60 %).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import list_vehicles, load_vehicle, with_predictive_form
from app.routing.router import RegionRouter, RouteNotFoundError, RouteOptions

OPTIONS = RouteOptions(k=3, max_accel_mps2=2.5, signals="expected")
J_PER_KWH = 3.6e6
PAIRS = 8


def _pairs(region, seed: int, n: int) -> list:
    """Graph nodes moved 5–20 m off the network, at least 300 m apart (as the benchmark)."""
    rng = np.random.default_rng(seed)
    lat0 = np.radians(float(np.mean(region.node_lat)))
    kx, ky = 111_320 * np.cos(lat0), 110_540
    out = []
    while len(out) < n:
        a, b = rng.integers(region.n_nodes, size=2)
        dx = (region.node_lon[b] - region.node_lon[a]) * kx
        dy = (region.node_lat[b] - region.node_lat[a]) * ky
        if np.hypot(dx, dy) < 300.0:
            continue
        pts = []
        for node in (a, b):
            r, th = rng.uniform(5, 20), rng.uniform(0, 2 * np.pi)
            pts.append((float(region.node_lon[node] + r * np.cos(th) / kx),
                        float(region.node_lat[node] + r * np.sin(th) / ky)))  # fmt: skip
        out.append(tuple(pts))
    return out


def _scores(rr: RegionRouter, vehicle, pairs) -> dict:
    regrets, errors = [], []
    for o, d in pairs:
        try:
            routes, _ = rr.route(rr.snap(*o), rr.snap(*d), vehicle, OPTIONS)
        except RouteNotFoundError:
            continue
        distinct = {tuple(ev.edges): ev for ev in routes}.values()
        pred = np.array([ev.energy_j for ev in distinct])
        full = np.array([ev.energy_full_j for ev in distinct])
        best = full.min()
        regrets.append((full[np.argmin(pred)] - best) / max(abs(best), 0.1 * J_PER_KWH))
        errors.extend((pred - full) / np.maximum(np.abs(full), 0.25 * J_PER_KWH))
    r, e = np.array(regrets), np.array(errors)
    assert r.size >= PAIRS - 1
    return {"within": float(np.mean(r <= 0.005)), "mean_regret": float(r.mean()),
            "median": float(np.median(e)), "p90": float(np.percentile(e, 90))}  # fmt: skip


@pytest.fixture(scope="module")
def routers(andorra, monaco):
    return {"andorra": RegionRouter(andorra), "monaco": RegionRouter(monaco)}


@pytest.mark.parametrize("region", ["andorra", "monaco"])
@pytest.mark.parametrize("name", list_vehicles())
def test_loss_form_picks_what_the_full_model_picks(routers, region, name):
    rr = routers[region]
    s = _scores(rr, load_vehicle(name), _pairs(rr.region, 12, PAIRS))
    assert s["within"] == 1.0, s  # the sample's every pick (>= 95 % of 25 in the benchmark)
    assert s["mean_regret"] <= 0.003, s
    assert abs(s["median"]) <= 0.05, s
    assert s["p90"] <= 0.10, s


def test_thesis_form_misses_on_hills(routers):
    """The baseline on the same sample: the Leaf's thesis form over-charges Andorra's climbs
    (its routes' median error is far beyond ±5 %), which the loss form corrects."""
    rr = routers["andorra"]
    s = _scores(rr, with_predictive_form(load_vehicle("leaf-2013"), "thesis"),
                _pairs(rr.region, 12, PAIRS))  # fmt: skip
    assert s["median"] > 0.2, s

"""Returned routes are drivable (issue 11, item 1).

Facts checked:

* on Andorra's real hills every route returned for every catalogued vehicle at the
  most aggressive driver (3.5 m/s²) is feasible for the full powertrain model, and most
  of them are shaped by the vehicle's limits somewhere (``limited_s`` > 0);
* the same queries synthesized as the driver's wish alone (``vehicle_limits=False``,
  the thesis's synthesis) are mostly beyond the motor's or battery's power: the check
  above is not vacuous;
* a route that stalls ranks after every route that can be driven, and is never the
  eco or the fastest route while a drivable one exists.

The full study (three regions, three drivers, 25 pairs each) is
``python -m benchmarks feasibility`` (docs/vehicle_limits.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import list_vehicles, load_vehicle
from app.routing.router import (
    EvaluatedRoute,
    RegionRouter,
    RouteOptions,
    route_summary,
    select_routes,
)
from benchmarks.bench_route import pairs_in_band

N_PAIRS = 4


@pytest.fixture(scope="module")
def andorra_router(andorra):
    return RegionRouter(andorra)


def _answers(rr: RegionRouter, vehicle, options: RouteOptions, seed: int) -> list:
    pairs = pairs_in_band(rr.region, np.random.default_rng(seed), N_PAIRS)
    return [rr.route(rr.snap(*o), rr.snap(*d), vehicle, options)[0] for o, d, _ in pairs]


@pytest.mark.parametrize("name", list_vehicles())
def test_every_returned_route_is_drivable_on_andorra(andorra_router, name):
    veh = load_vehicle(name)
    capped = _answers(andorra_router, veh, RouteOptions(max_accel_mps2=3.5, signals="expected"), 4)
    routes = [ev for rs in capped for ev in rs]
    assert all(ev.feasible for ev in routes), [ev.message for ev in routes if not ev.feasible]
    assert sum(ev.limited_s > 0 for ev in routes) >= len(routes) / 2
    wish_opts = RouteOptions(max_accel_mps2=3.5, signals="expected", vehicle_limits=False)
    wish = [ev for rs in _answers(andorra_router, veh, wish_opts, 4) for ev in rs]
    assert sum(not ev.feasible for ev in wish) >= len(wish) / 2


def _route(energy_j: float, ttt_s: float, *, feasible: bool, n: int) -> EvaluatedRoute:
    return EvaluatedRoute(
        edges=[n], start_offset_m=0.0, end_offset_m=1.0, energy_j=energy_j,
        energy_full_j=energy_j, tractive_j=energy_j, ttt_s=ttt_s, distance_m=1000.0,
        stops={}, feasible=feasible,
        message="" if feasible else "the vehicle cannot drive this route",
    )  # fmt: skip


def test_a_route_that_stalls_ranks_after_every_drivable_one():
    stalled = _route(1.0e6, 100.0, feasible=False, n=0)  # least energy and quickest
    a = _route(2.0e6, 150.0, feasible=True, n=1)
    b = _route(3.0e6, 120.0, feasible=True, n=2)
    chosen = select_routes([stalled, a, b], k=3)
    assert chosen == [a, b, stalled]
    assert a.flags["eco"] and b.flags["fastest"]
    assert not stalled.flags["eco"] and not stalled.flags["fastest"]
    summary = route_summary([stalled, a, b])
    assert summary["eco_saving_pct"] == pytest.approx(100.0 * (3.0 - 2.0) / 3.0)

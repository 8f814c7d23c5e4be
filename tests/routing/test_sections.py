"""Section-wise evaluation (app/routing/sections.py) is the end-to-end synthesis, in parts.

Facts checked:

* a synthesized route is at rest at every stop, and a section's plan never looks
  past one (app/synthesis/route_profile.py, thesis §1.8), so synthesizing a path's
  stop-to-stop sections apart gives the profile of synthesizing it whole with the
  sample grid restarted at each stop: the same time to rounding (1e-9) and the same
  energy to 1e-6 (rounding: measured up to 4e-8 on the 2013 Andorra since issue 11's synthesis
  and predictive model, 1e-10 before; test_distinct_routes.py sees up to 2.5e-7);
* against the whole path on one uninterrupted 0.1 s grid, only where the samples
  fall differs: the energies agree to 0.3 % or 1 kJ per section (measured: up to 0.19 %,
  with or without the vehicle's limits, on a 2013 Andorra route whose last braking runs down
  a −25 % grade: the steps at the end of a braking fall in or out of the predictive
  model's acceleration dead band depending on the grid; up to 0.5 kJ per section on a
  Monaco route through four roundabouts, each restart moving the grid by up to a step at
  a launch);
* what a section costs does not depend on which candidate met it first (the
  cache is per query, the order of candidates arbitrary);
* the joined profile is one valid profile whose predictive energy, time and
  distance are the route's, and it is the whole route's synthesis sample for sample
  (batches sample cruises and dwells at their ends only; joining refills them);
* the full-model figures of a returned route, summed per section, are those of
  ``evaluate`` on the whole route's profile (feasibility and its message included),
  to 1e-6 or 50 J: a sample on a stop line where a grade break falls carries either
  side's grade by rounding (it depends on where the batch lays the section), and the
  full model holds the car on the mean of the two during the last 0.1 s of braking
  (~1e-7 m/s): 36 J on one Monaco route; the predictive energy moves by 2e-5 J.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import evaluate, load_vehicle
from app.energy.traction import traction_limits
from app.routing.path_plan import path_plan
from app.routing.router import RegionRouter, RouteOptions, predictive_energy_j
from app.routing.sections import SectionCache
from app.synthesis import DriverModel, synthesize_route


def _routes(region, n_pairs: int, seed: int, signals: str = "red", *, pairs):
    rr = RegionRouter(region)
    veh = load_vehicle("leaf-2013")
    opt = RouteOptions(k=3, signals=signals)
    out = []
    for routes in pairs(rr, veh, opt, seed):
        if routes[0].distance_m > 500:
            out.append(routes)
        if len(out) == n_pairs:
            break
    return rr, veh, opt, out


def _whole(region, ev, opt, *, restart: bool, vehicle):
    plan = path_plan(region, ev.edges, start_offset_m=ev.start_offset_m,
                     end_offset_m=ev.end_offset_m, red=opt.signals == "red")  # fmt: skip
    traction = traction_limits(vehicle) if opt.vehicle_limits else None
    return synthesize_route(plan.segments, DriverModel(opt.max_accel_mps2), dt_s=opt.dt_s,
                            grade_breaks_m=plan.grade_breaks_m, grade_values=plan.grade_values,
                            sample_grade_breaks=True, restart_grid_at_stops=restart,
                            traction=traction)  # fmt: skip


@pytest.mark.parametrize("name", ["monaco", "andorra"])
def test_sections_are_the_whole_route_synthesis(request, routes_between_random_nodes, name):
    region = request.getfixturevalue(name)
    _rr, veh, opt, found = _routes(region, 6, seed=5, pairs=routes_between_random_nodes)
    n_sections = []
    for routes in found:
        for ev in routes:
            whole = _whole(region, ev, opt, restart=True, vehicle=veh)
            assert ev.energy_j == pytest.approx(predictive_energy_j(whole, veh), rel=1e-6)
            assert ev.ttt_s == pytest.approx(whole.duration_s, rel=1e-9)
            # The full-model figures summed per section are evaluate()'s of the whole.
            res = evaluate(whole, veh)
            assert ev.energy_full_j == pytest.approx(res.terminal_j, rel=1e-6, abs=50.0)
            assert ev.tractive_j == pytest.approx(res.tractive.net_j, rel=1e-6, abs=1.0)
            assert (ev.feasible, ev.message) == (res.feasible, res.message)
            # The joined profile (cruises and dwells refilled) is the whole one, sample
            # for sample (the grade but at grade breaks and at rest: a sample at a break,
            # or standing at a stop where one falls, may carry either side's value; so
            # may the acceleration at a break where the vehicle's limit binds, since the
            # limit changes with the grade there: seen at a 17 -> 20 % break in Andorra).
            joined = ev.profile
            for name_ in ("t_s", "x_m", "v_mps", "elevation_m"):
                np.testing.assert_allclose(getattr(joined, name_), getattr(whole, name_),
                                           atol=1e-6)  # fmt: skip
            g = whole.grade
            at_break = np.zeros(len(g), dtype=bool)
            at_break[1:-1] = (g[1:-1] != g[:-2]) | (g[1:-1] != g[2:])
            np.testing.assert_allclose(joined.a_mps2[~at_break], whole.a_mps2[~at_break],
                                       atol=1e-6)  # fmt: skip
            inside = np.flatnonzero((g[1:-1] == g[:-2]) & (g[1:-1] == g[2:])) + 1
            inside = inside[whole.v_mps[inside] > 1e-3]
            np.testing.assert_allclose(joined.grade[inside], g[inside], atol=1e-6)
            plain = _whole(region, ev, opt, restart=False, vehicle=veh)
            n_sections.append(len(ev.case_sections[0][1]))
            assert ev.energy_j == pytest.approx(predictive_energy_j(plain, veh), rel=3e-3,
                                                abs=1e3 * n_sections[-1])  # fmt: skip
    assert max(n_sections) >= 3  # the check covered routes with several stops


@pytest.mark.parametrize("name", ["monaco", "andorra"])
def test_a_section_costs_the_same_whoever_meets_it_first(
    request, routes_between_random_nodes, name
):
    region = request.getfixturevalue(name)
    rr, veh, opt, found = _routes(region, 4, seed=9, pairs=routes_between_random_nodes)
    for routes in found:
        evs = [(ev.edges, ev.start_offset_m, ev.end_offset_m) for ev in routes]
        shared = SectionCache()
        forward = [rr.evaluate_path(e, veh, opt, start_offset_m=s, end_offset_m=t, full=False,
                                    sections=shared).energy_j for e, s, t in evs]  # fmt: skip
        backward = SectionCache()
        for (e, s, t), f in zip(reversed(evs), reversed(forward), strict=True):
            alone = rr.evaluate_path(e, veh, opt, start_offset_m=s, end_offset_m=t, full=False)
            late = rr.evaluate_path(e, veh, opt, start_offset_m=s, end_offset_m=t, full=False,
                                    sections=backward)  # fmt: skip
            assert alone.energy_j == pytest.approx(f, rel=1e-9)
            assert late.energy_j == pytest.approx(f, rel=1e-9)


def test_joined_profile_is_the_route(monaco, routes_between_random_nodes):
    _rr, veh, _opt, found = _routes(
        monaco, 4, seed=3, signals="expected", pairs=routes_between_random_nodes
    )
    for routes in found:
        for ev in routes:
            energy = sum(w * predictive_energy_j(p, veh) for w, p in ev.cases)
            assert energy == pytest.approx(ev.energy_j, rel=1e-9)
            for _, prof in ev.cases:
                assert np.all(np.diff(prof.t_s) > 0)
                assert prof.x_m[-1] == pytest.approx(ev.distance_m, abs=1e-6)
                assert prof.v_mps[[0, -1]] == pytest.approx([0.0, 0.0], abs=1e-9)
            assert sum(w * p.duration_s for w, p in ev.cases) == pytest.approx(ev.ttt_s, rel=1e-9)

"""A route's ends lie inside edges: the additive weights launch from rest at the origin's
offset and brake to rest at the destination's (app/routing/weights.py, Weights.endpoint).

Checked on the real Andorra graph against the end-to-end synthesis of one-edge routes
that start halfway along a long edge whose grade changes along it (before, the launch
was charged at the edge's start, on the grade there).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import load_vehicle
from app.routing import router as P
from app.synthesis import DriverModel
from app.synthesis.hill import transition_distances_m


@pytest.fixture(scope="module")
def setup(andorra):
    rr = P.RegionRouter(andorra)
    veh = load_vehicle("leaf-2013")
    opt = P.RouteOptions(k=3, signals="red")
    return rr, veh, opt, rr.weights(veh, opt)


def _cases(rr, w, n=12):
    """Long edges whose grade at their start and halfway along differ by > 4 points."""
    r = rr.region
    L = r.edge_length_m
    launch = transition_distances_m(0.0, w.cruise_speed_mps, DriverModel(2.5))
    out = []
    for e in np.flatnonzero(L > 2.0 * launch + 200.0):
        lo, hi = r.gp_ptr[e], r.gp_ptr[e + 1]
        off, g = r.gp_offset_m[lo:hi], r.gp_grade[lo:hi]
        mid = g[max(np.searchsorted(off, L[e] / 2, side="right") - 1, 0)]
        if abs(g[0] - mid) > 0.04:
            out.append(int(e))
    return out[:n]


def test_launch_from_an_offset_is_on_the_grade_there(setup):
    """One-edge routes from halfway along to the edge's end, on Andorra (12 edges): the
    additive energy is within 1 % of the synthesis in the median (measured 0.48 % on the
    2013 extract), and charging the launch at the edge's start, as before, misses by far
    more (measured 26 %)."""
    rr, veh, opt, bundle = setup
    w = bundle.weights
    cases = _cases(rr, w)
    assert len(cases) >= 5
    new_err, old_err = [], []
    for e in cases:
        L = float(rr.region.edge_length_m[e])
        so, eo = L / 2, L
        ev = rr.evaluate_path([e], veh, opt, start_offset_m=so, end_offset_m=eo, full=False)
        add, _ = rr.additive_cost(bundle, [e], so, eo)
        # The former rule: launch at the edge's start, cruise energy scaled by length.
        old = w.start_energy_j[e] + 0.5 * w.edge_energy_j[e] + w.end_energy_j[e]
        new_err.append(abs(add - ev.energy_j) / abs(ev.energy_j))
        old_err.append(abs(old - ev.energy_j) / abs(ev.energy_j))
    new_err, old_err = np.array(new_err), np.array(old_err)
    assert np.median(new_err) < 0.01
    assert np.median(old_err) > 2.0 * np.median(new_err)

"""Additive weights against end-to-end re-synthesis of the routes they return (issue 5).

Issue 5's target: the median |additive − re-synthesized| / max(|re-synthesized|,
0.1 kWh) of the returned routes (k = 3, signals red) under 2 %. Expected numbers,
measured on the real graphs for the first 60 routes returned for the seeded
node-to-node pairs below: Monaco
1.89 % (3.26 % with the earlier sustainable speeds and transitions clamped to their
edge or forced chain), Andorra 0.91 % (1.80 %); the limits sit between the two. On
the benchmark's 100 snapped pairs (300 routes): Monaco 1.56 % (3.36 %), Andorra
0.98 % (1.55 %). The travel time is within ~0.3–0.7 % (4–7 % before). Andorra's figures
are the 2013 extract's; the test runs on the 2021 default, within the same limit.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import load_vehicle
from app.routing.router import RegionRouter, RouteOptions


@pytest.mark.parametrize(("name", "limit"), [("monaco", 0.0225), ("andorra", 0.013)])
def test_additive_energy_of_returned_routes_is_close_to_their_synthesis(
    request, routes_between_random_nodes, name, limit
):
    """Limits a little above the measured medians (module docstring): they fail with the
    earlier weights; the 2 % target itself is the benchmark's, over its 300 routes."""
    region = request.getfixturevalue(name)
    rr = RegionRouter(region)
    veh = load_vehicle("leaf-2013")
    opt = RouteOptions(k=3, signals="red")
    err, terr = [], []
    for routes in routes_between_random_nodes(rr, veh, opt, seed=7):
        if len(err) >= 60:
            break
        for ev in routes:
            if ev.additive_energy_j is not None and np.isfinite(ev.additive_energy_j):
                err.append((ev.additive_energy_j - ev.energy_j) / max(abs(ev.energy_j), 3.6e5))
                terr.append((ev.additive_time_s - ev.ttt_s) / ev.ttt_s)
    err, terr = np.abs(err), np.abs(terr)
    assert np.median(err) < limit, np.median(err)
    assert np.median(terr) < 0.02, np.median(terr)


# OSM nodes from 2976043090 (way 320312559, 60 km/h) to 287397030, a roundabout entry on
# the 2021 Andorra extract, the two ways between 3268159386 and 3268159365: on way 320312559
# itself, or the 50 km/h detour over ways 320312565 and 320312561 that rejoins it 108.5 m
# before the roundabout on a -22 % grade. The detour's last launch (50 -> 60 km/h, 68 m) and
# the braking to rest (107 m) do not fit in those 108.5 m: the synthesis holds 51.5 km/h.
VIA_60 = [2976043090, 3268159386, 3268159375, 3268159365, 287397030]
VIA_50 = [2976043090, 3268159386, 3268159377, 3268159361, 3268159365, 287397030]


def test_a_launch_into_a_run_too_short_for_it_is_charged_as_driven(andorra):
    """The additive energy of both paths equals their re-synthesized energy to 1 kJ
    (measured: 0.07 and 0.02 kJ, red), so the weights rank them as the synthesis does
    (the 50 km/h detour 23.2 kJ cheaper). Before, the launch to 60 km/h was charged in
    full over the braking that overlaps it: the detour 38.8 kJ above its synthesis, the
    dearer of the two, and the router missed the eco route through it (issue 19).
    Measured on this path with leaf-2013, max_accel 2.5 m/s², signals red."""
    rr = RegionRouter(andorra)
    veh = load_vehicle("leaf-2013")
    opt = RouteOptions(k=3, signals="red")
    bundle = rr.weights(veh, opt)
    synth, add = [], []
    for nodes in (VIA_60, VIA_50):
        edges = rr.edges_from_nodes(nodes)
        end_m = float(andorra.edge_length_m[edges[-1]])
        synth.append(rr.evaluate_path(edges, veh, opt, full=False).energy_j)
        add.append(rr.additive_cost(bundle, edges, 0.0, end_m)[0])
    assert np.allclose(add, synth, rtol=0.0, atol=1e3), (add, synth)
    assert synth[1] < synth[0] and add[1] < add[0]

"""The cost model's bounded-memory machinery (app/routing/weights.py), on real graphs.

The weights are integrated in chunks, the endpoint tables on demand, and the grade of a
sample read in its edge's own coordinate; none of that may change a number.
"""

from __future__ import annotations

import numpy as np
import pytest

from app import parallel
from app.energy import PredictivePower, load_vehicle
from app.energy.traction import traction_limits
from app.energy.tractive import road_load_n
from app.routing import router as P
from app.routing import weights as W
from app.synthesis import DriverModel
from app.synthesis.hill import launch_samples, transition_distances_m


def _weights(region, turn_ids, vehicle, signals="red"):
    return W.compute_weights(region, DriverModel(2.5), PredictivePower(vehicle),
                             vehicle.accessory_w, turn_ids=turn_ids, signals=signals,
                             p_red=0.4, traction=traction_limits(vehicle))  # fmt: skip


@pytest.fixture(scope="module")
def monaco_router(monaco):
    return P.RegionRouter(monaco)


def test_chunk_size_does_not_change_a_weight(monaco_router, monkeypatch):
    """Every transition is integrated on its own row: 2^16 samples per chunk or 48 (one
    transition at a time) give the same weights (to rounding: numpy may sum a row's
    samples in another order for another number of rows)."""
    rr = monaco_router
    veh = load_vehicle("leaf-2013")
    big = _weights(rr.region, rr.turn_ids, veh)
    monkeypatch.setattr(W, "CHUNK_SAMPLES", W.TRANSITION_SAMPLES)
    small = _weights(rr.region, rr.turn_ids, veh)
    for name in ("cruise_speed_mps", "edge_energy_j", "turn_energy_j", "turn_time_s"):
        assert np.allclose(getattr(big, name), getattr(small, name), rtol=1e-12, atol=1e-9)
    e = np.arange(0, rr.region.n_edges, 7)
    for start in (True, False):
        a, b = big.ends.rows(e, start=start), small.ends.all(rr.region.n_edges, start=start)
        assert np.allclose(a[0], b[0][e], rtol=1e-12, atol=1e-9)
        assert np.allclose(a[1], b[1][e], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("signals", ["red", "expected"])
def test_weights_on_the_pool_equal_one_thread(andorra, signals, monkeypatch):
    """A weight set's transition chunks and plateau bisections split over threads
    (app/parallel.py) write their own rows: the weights are one thread's bit for bit.
    Small chunks and a low split make Andorra take both paths many times over."""
    rr = P.RegionRouter(andorra)
    veh = load_vehicle("leaf-2013")
    monkeypatch.setattr(W, "CHUNK_SAMPLES", 64 * W.TRANSITION_SAMPLES)
    monkeypatch.setattr(W, "PLATEAU_SPLIT", 64)
    monkeypatch.setattr(parallel, "THREADS", 1)
    one = _weights(rr.region, rr.turn_ids, veh, signals)
    monkeypatch.setattr(parallel, "THREADS", 4)
    pooled = _weights(rr.region, rr.turn_ids, veh, signals)
    for name in ("cruise_speed_mps", "edge_energy_j", "edge_time_s", "turn_energy_j",
                 "turn_time_s"):  # fmt: skip
        assert np.array_equal(getattr(one, name), getattr(pooled, name)), name


def test_run_all_keeps_order_and_raises_after_every_part_ended(monkeypatch):
    monkeypatch.setattr(parallel, "THREADS", 2)
    assert parallel.run_all(lambda i: i * i, range(7), pool="test") == [0, 1, 4, 9, 16, 25, 36]
    done = []

    def task(i):
        if i == 0:
            raise ValueError("part 0")
        done.append(i)

    with pytest.raises(ValueError, match="part 0"):
        parallel.run_all(task, range(5), pool="test")
    assert sorted(done) == [1, 2, 3, 4]


def test_endpoint_tables_on_demand_equal_the_whole_table(monaco_router):
    """A query's end edges, asked in any order and twice (the second time from the cache),
    get the rows of the table computed for every edge (to rounding: numpy may sum a
    row's 48 samples in another order for another number of rows); "expected" blends the
    two cases' tables with p_red as it blends every other weight."""
    rr = monaco_router
    veh = load_vehicle("bolt-2017")
    w = _weights(rr.region, rr.turn_ids, veh, signals="expected")
    red = _weights(rr.region, rr.turn_ids, veh, signals="red")
    green = _weights(rr.region, rr.turn_ids, veh, signals="green")
    n = rr.region.n_edges
    e = np.array([5, 3, 5, n - 1, 0])
    for start in (True, False):
        whole = w.ends.all(n, start=start)
        for _ in range(2):
            got = w.ends.rows(e, start=start)
            assert np.allclose(got[0], whole[0][e], rtol=1e-12, atol=1e-9)
            assert np.allclose(got[1], whole[1][e], rtol=1e-12, atol=1e-12)
        r_e, g_e = red.ends.all(n, start=start)[0], green.ends.all(n, start=start)[0]
        assert np.array_equal(whole[0], 0.4 * r_e + 0.6 * g_e)
    assert np.array_equal(w.turn_energy_j, 0.4 * red.turn_energy_j + 0.6 * green.turn_energy_j)


def test_a_position_past_an_edge_end_reads_that_edge(andorra):
    """With no continuation, a position past an edge's end is clamped to it and reads the
    edge's own last grade piece. (The lookup in a region-wide coordinate did not: at
    ~5.5e5 m the float spacing exceeds the 1e-12·L clamp, and edge 1507 of the 2013
    Andorra read the next edge's -0.4 % instead of its own 15.1 % at its end.)"""
    r = andorra
    g = W._GradeLookup(r)
    e = np.arange(r.n_edges)
    last = r.gp_grade[r.gp_ptr[1:] - 1]
    assert np.array_equal(g.at(e, r.edge_length_m + 50.0), last)
    assert np.array_equal(g.at(e, r.edge_length_m), last)
    assert np.array_equal(g.at(e, np.full(e.size, -3.0)), r.gp_grade[r.gp_ptr[:-1]])


def test_launch_samples_integrate_to_the_closed_form_distance():
    """The midpoint samples of a launch 0 → 50 km/h at 2.5 m/s² cover the closed-form
    distance of docs/model.md §1 (hill.transition_distance_m) to the midpoint rule's O(dt²)
    error, end at the target speed, and keep the peak acceleration."""
    d = DriverModel(2.5)
    lo, hi = np.array([0.0, 5.0]), np.array([50 / 3.6, 6.0])
    dt, _, v, a, _, dist = launch_samples(lo, hi, d, 480)
    assert np.allclose(dist, transition_distances_m(lo, hi, d))
    assert np.allclose(np.sum(v * dt, axis=1), dist, rtol=1e-5)
    assert np.all(v[:, -1] < hi) and np.allclose(v[:, -1], hi, atol=1e-3)
    assert a.max() <= 2.5 + 1e-12 and np.isclose(a[0].max(), 2.5, atol=1e-3)


def test_traction_limits_road_load_is_the_glider_model():
    """The synthesis's road load is the energy layer's: leaf-2013 at 20 m/s on +5 % is
    c0·cosβ + c1·v·cosβ + c2·v² + m·g·sinβ (thesis Eq. 1-4), by hand."""
    veh = load_vehicle("leaf-2013")
    lim = traction_limits(veh)
    gl = veh.glider
    cos_b = 1.0 / np.sqrt(1.0 + 0.05**2)
    hand = (gl.c0_n + gl.c1_n_per_mps * 20.0) * cos_b + gl.c2_n_per_mps2 * 400.0
    hand += gl.mass_kg * 9.80665 * 0.05 * cos_b
    assert np.isclose(lim.road_force_n(20.0, 0.05), hand, rtol=1e-12)
    assert np.isclose(road_load_n(20.0, 0.05, gl), hand, rtol=1e-12)


@pytest.mark.parametrize("red", [True, False])
def test_run_lengths_walked_per_chain_equal_the_rounds(andorra, red):
    """likely_run_speeds' run lengths, walked once per chain, are the 64 rounds over every
    edge float for float (the nested sums in the rounds' order, the same end edges), on
    Andorra's real continuations with its signals red and green; Andorra has runs longer
    than 64 edges (cycles), for which all 64 rounds run and the walk applies."""
    from app.routing.path_plan import dwell_table

    r = andorra
    out_deg = np.diff(r.node_out_ptr)
    turn_ids = np.flatnonzero(~r.turn_uturn | (out_deg[r.edge_v[r.turn_from_edge]] == 1))
    cont = W.continuations(r, turn_ids)
    stops = dwell_table(red)[0][r.edge_end_stop]
    lim = np.asarray(r.edge_speed_kph, dtype=np.float64)
    ns, ps = np.maximum(cont.next_edge, 0), np.maximum(cont.prev_edge, 0)
    jf = (cont.next_edge >= 0) & ~stops & (lim[ns] == lim)
    jb = (cont.prev_edge >= 0) & ~stops[ps] & (lim[ps] == lim)
    L = np.asarray(r.edge_length_m, dtype=np.float64)
    args = (L, ns, ps, jf, jb, W.MAX_SPILL_HOPS, W.RUN_CAP_M)
    assert W._chain_runs(L, ns, jf, W.MAX_SPILL_HOPS, W.RUN_CAP_M)[2]  # the walk applies
    for walked, rounds in zip(W._runs(*args), W._runs_by_rounds(*args), strict=True):
        assert np.array_equal(walked, rounds)


# Sums of the edge energies, turn energies and turn times (J, J, s) over every edge and
# turn (the planner's turn ids, the planner's power closure): (vehicle, max_accel, signals,
# p_red, traction limits) -> sums. Where they come from: the numpy cost model these
# kernels replaced (main at bf5d3a2 with the short-entry launches of c238de8, commit
# baf292f), run under the stop rules of then, gave sums the compiled model matched bit for
# bit (docs/cost_model.md). Issue 21 then made roundabout entries yields and capped their
# rings at 35 km/h, a change of the model both read; the sums below are the compiled
# model's under the new rules (the roundabout commit of issue 21), so the test guards that the
# weights change only when the model is meant to.
MAIN_SUMS = {
    "andorra_2013": {
        ("leaf-2013", 2.0, "red", 0.5, True): (354146894.10116667, 16933761.556175098,
                                               8026.310464225727),
        ("leaf-2013", 3.0, "expected", 0.5, True): (354543822.012048, 17995096.484735675,
                                                    4904.5017127866),
        ("leaf-2013", 1.5, "expected", 0.3, False): (354069983.8880091, 7202399.069527477,
                                                     6548.825013526173),
        ("bolt-2017", 3.5, "expected", 0.7, True): (371688708.89393866, 43298804.91743912,
                                                    5107.245327866147),
        ("zoe-2022", 1.0, "red", 0.5, False): (345936289.30041134, 8021731.471944837,
                                               12887.903007412071),
    },
    "monaco": {
        ("leaf-2013", 2.0, "red", 0.5, True): (32664737.089787606, 3140383.460373817,
                                               1910.0381994263644),
        ("leaf-2013", 2.5, "green", 0.5, True): (32666013.567670092, 1058225.771310453,
                                                 365.8589723054031),
        ("bolt-2017", 3.5, "expected", 0.7, True): (35361214.133112125, 5255417.748996185,
                                                    1216.0246486008073),
        ("zoe-2022", 2.5, "expected", 0.5, True): (29178830.924425516, 1881888.2839602672,
                                                   1066.393232404586),
    },
}  # fmt: skip


@pytest.mark.parametrize("name", ["andorra_2013", "monaco"])
def test_weights_equal_the_numpy_cost_models(name, request):
    """The compiled cost model's weights, to 1e-9 relative, on Andorra 2013 and Monaco, for
    red, green and expected signals, three vehicles, with and without traction limits:
    the numpy model it replaced matched them bit for bit under the old stop rules; the
    sums are now the compiled model's under issue 21's (MAIN_SUMS says how)."""
    region = request.getfixturevalue(name)
    turn_ids = P.RegionRouter(region).turn_ids
    for (veh_name, accel, signals, p_red, limits), sums in MAIN_SUMS[name].items():
        veh = load_vehicle(veh_name)
        w = W.compute_weights(region, DriverModel(accel), PredictivePower(veh),
                              veh.accessory_w, turn_ids=turn_ids, signals=signals,
                              p_red=p_red,
                              traction=traction_limits(veh) if limits else None)  # fmt: skip
        got = (w.edge_energy_j.sum(), w.turn_energy_j.sum(), w.turn_time_s.sum())
        assert got == pytest.approx(sums, rel=1e-9, abs=0.0), (veh_name, accel, signals)


@pytest.mark.parametrize("name", ["andorra_2013", "monaco", "andorra"])
def test_reused_turns_equal_every_turn_integrated(name, request):
    """A weight set reuses work: the green case of ``expected`` takes the red case's turn
    where nothing it reads differs, and the negative-cycle repair integrates again only
    the turns a lowered edge touches. Both must give what integrating every turn at the
    final speeds gives. A launch reads up to MAX_SPILL_HOPS + 1 edges ahead
    (``_short_entry_runs``): before that was followed, the 2013 map's green case missed
    by 0.09 % of its turn energy."""
    region = request.getfixturevalue(name)
    turn_ids = P.RegionRouter(region).turn_ids
    veh = load_vehicle("leaf-2013")
    driver, power = DriverModel(3.0), PredictivePower(veh)
    traction = traction_limits(veh)
    args = (region, turn_ids, driver, power, veh.accessory_w)
    red = W._case_weights(*args, red=True, traction=traction)
    green = W._case_weights(*args, red=False, traction=traction, other=red)
    cont = W.continuations(region, turn_ids)
    every = np.arange(len(region.turn_from_edge))
    for case in (red, green):
        w = case.weights
        e, t = W._turn_weights(region, w.cruise_speed_mps, every, case.stops, case.dwell,
                               W._GradeLookup(region), cont, power, driver, veh.accessory_w,
                               traction)  # fmt: skip
        np.testing.assert_allclose(w.turn_energy_j, e, rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(w.turn_time_s, t, rtol=1e-9, atol=1e-9)

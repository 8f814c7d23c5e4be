"""Route plans into profiles: continuity, exact lengths, limits, stops and transitions.

The expected facts are kinematic identities of the model (docs/model.md §1): a
profile covers the route exactly, never exceeds a segment's limit, is
continuous in speed and acceleration (jerk is the only discontinuous
quantity), and brakes into a slower segment before it, accelerating out into
a faster one after its start.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.synthesis import (
    DriverModel,
    Segment,
    critical_distance_m,
    synthesize_route,
    transition_distance_m,
)

KPH = 1 / 3.6


def _limits_at(segments, x_m):
    """Speed limit under each position; at a boundary, the higher of the two sides."""
    starts = np.cumsum([0.0] + [s.length_m for s in segments])
    lim = np.array([s.speed_limit_mps for s in segments])
    n = len(segments)
    right = np.clip(np.searchsorted(starts, x_m, side="right") - 1, 0, n - 1)
    left = np.clip(np.searchsorted(starts, x_m, side="left") - 1, 0, n - 1)
    return np.maximum(lim[right], lim[left])


def _assert_continuous(prof, driver):
    dt = np.diff(prof.t_s)
    # |Δa| ≤ J·dt and |Δv| ≤ a_max·dt: no jumps beyond one step of the peak jerk.
    jerk = driver.peak_jerk_mps3
    assert np.all(np.abs(np.diff(prof.a_mps2)) <= jerk * dt + 1e-9)
    assert np.all(np.abs(np.diff(prof.v_mps)) <= driver.max_accel_mps2 * dt + 1e-9)
    assert np.all(np.diff(prof.x_m) >= -1e-12)


segment_st = st.builds(
    lambda length, kph, stop, dwell, grade: Segment.kph(
        length, kph, stop_at_end=stop, dwell_s=dwell if stop else 0.0, grade=grade
    ),
    length=st.one_of(st.just(0.0), st.floats(0.0, 50.0), st.floats(0.0, 3000.0)),
    kph=st.one_of(st.sampled_from([2.0, 5.0, 30.0, 50.0, 90.0, 130.0]), st.floats(1.0, 150.0)),
    stop=st.booleans(),
    dwell=st.floats(0.0, 30.0),
    grade=st.floats(-0.15, 0.15),
)


@settings(max_examples=300, deadline=None)
@given(
    segments=st.lists(segment_st, min_size=1, max_size=15).filter(
        lambda segs: sum(s.length_m for s in segs) > 1e-3
    ),
    accel=st.floats(0.3, 6.0),
)
def test_any_plan_covers_the_route_exactly_within_limits(segments, accel):
    driver = DriverModel(accel)
    prof = synthesize_route(segments, driver, dt_s=0.1)
    total = sum(s.length_m for s in segments)
    assert prof.distance_m == pytest.approx(total, rel=1e-9, abs=1e-6)
    assert prof.v_mps[0] == 0.0 and prof.v_mps[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(prof.v_mps <= _limits_at(segments, prof.x_m) + 1e-6)
    _assert_continuous(prof, driver)
    assert prof.meta["dwell_s"] == pytest.approx(sum(s.dwell_s for s in segments))


def test_time_and_distance_do_not_drift_with_the_step():
    segs = [
        Segment.kph(700, 50),
        Segment.kph(35, 30, stop_at_end=True, dwell_s=12.3),
        Segment.kph(1500, 90),
        Segment.kph(90, 70),
    ]
    drv = DriverModel(2.5)
    coarse, fine = synthesize_route(segs, drv, dt_s=0.7), synthesize_route(segs, drv, dt_s=0.01)
    assert coarse.duration_s == pytest.approx(fine.duration_s, abs=1e-9)
    assert coarse.distance_m == pytest.approx(fine.distance_m, abs=1e-9)
    # Uniform grid: every step but the last is exactly dt.
    assert np.allclose(np.diff(coarse.t_s)[:-1], 0.7)


def test_stops_are_at_rest_and_dwell_is_honoured():
    # One stop after 600 m with 25 s dwell (a red signal in the thesis).
    segs = [Segment.kph(600, 50, stop_at_end=True, dwell_s=25.0), Segment.kph(600, 50)]
    drv = DriverModel(2.5)
    prof = synthesize_route(segs, drv, dt_s=0.1)
    standing = (prof.v_mps == 0.0) & (prof.x_m > 1.0) & (prof.x_m < 1199.0)
    assert np.allclose(prof.x_m[standing], 600.0, atol=1e-9)
    # The samples at rest span the dwell, to within one step at either end.
    span = np.ptp(prof.t_s[standing])
    assert 25.0 - 2 * 0.1 - 1e-9 <= span <= 25.0 + 1e-9
    # Duration: two identical stop-to-stop modes plus the dwell.
    single = synthesize_route([Segment.kph(600, 50)], drv, dt_s=0.1)
    assert prof.duration_s == pytest.approx(2 * single.duration_s + 25.0, abs=1e-9)
    assert prof.meta["stops"] == 2


def test_braking_ends_at_a_slower_segment_and_acceleration_starts_after_a_faster_one():
    drv = DriverModel(2.5)
    segs = [Segment.kph(800, 70), Segment.kph(400, 30), Segment.kph(800, 90)]
    prof = synthesize_route(segs, drv, dt_s=0.01)
    # Braking 70 → 30 km/h ends exactly where the 30 zone starts (x = 800 m) ...
    d_down = transition_distance_m(30 * KPH, 70 * KPH, drv)
    v_at = np.interp([800.0 - d_down - 1.0, 800.0, 1200.0], prof.x_m, prof.v_mps)
    assert v_at[0] == pytest.approx(70 * KPH, abs=1e-3)
    assert v_at[1] == pytest.approx(30 * KPH, abs=1e-3)
    # ... and the speed is still 30 km/h at the start of the 90 zone, rising after it.
    assert v_at[2] == pytest.approx(30 * KPH, abs=1e-3)
    in_30 = (prof.x_m > 800.0 + 1e-6) & (prof.x_m < 1200.0 - 1e-6)
    assert np.allclose(prof.v_mps[in_30], 30 * KPH, atol=1e-9)
    assert np.interp(1200.0 + 50.0, prof.x_m, prof.v_mps) > 30 * KPH


def test_short_fast_segment_between_slow_ones_gets_a_lowered_plateau():
    # 25 m of 90 km/h between two 30 km/h stretches: far too short to reach 90.
    drv = DriverModel(2.5)
    segs = [Segment.kph(300, 30), Segment.kph(25, 90), Segment.kph(300, 30)]
    prof = synthesize_route(segs, drv, dt_s=0.05)
    bump = prof.v_mps[(prof.x_m > 300) & (prof.x_m < 325)]
    assert 30 * KPH < bump.max() < 90 * KPH
    plateau = prof.meta["plateau_mps"][1]
    need = 2 * transition_distance_m(30 * KPH, plateau, drv)
    assert need == pytest.approx(25.0, abs=1e-6)


def test_zero_length_and_walking_speed_segments():
    drv = DriverModel(1.5)
    segs = [
        Segment.kph(0.0, 50),
        Segment.kph(120, 3.0),
        Segment.kph(0.0, 80, stop_at_end=True),
        Segment.kph(0.0, 20),
        Segment.kph(5.0, 50),
    ]
    prof = synthesize_route(segs, drv, dt_s=0.1)
    assert prof.distance_m == pytest.approx(125.0, abs=1e-9)
    assert prof.v_mps.max() <= 50 * KPH
    # 120 m at 3 km/h takes at least 144 s.
    assert prof.duration_s > 120 / (3 * KPH)


def test_consecutive_segments_of_one_limit_drive_as_one_stretch():
    # A 1 km road split into forty 25 m edges is still one 0→50→0 mode.
    drv = DriverModel(2.5)
    split = synthesize_route([Segment.kph(25, 50, grade=0.01 * (i % 3)) for i in range(40)], drv)
    whole = synthesize_route([Segment.kph(1000, 50)], drv)
    assert split.duration_s == pytest.approx(whole.duration_s, abs=1e-9)
    assert split.peak_speed_mps == pytest.approx(50 * KPH)
    # Grade follows the segments: 2 % over the third 25 m edge.
    assert np.interp(62.5, split.x_m, split.grade) == pytest.approx(0.02)


def test_grade_profile_within_a_segment():
    seg = Segment(200.0, 15.0, grade_profile=((0.0, 0.05), (50.0, -0.02), (150.0, 0.0)))
    prof = synthesize_route([seg], DriverModel(2.5), dt_s=0.05)
    for x, g in ((25.0, 0.05), (100.0, -0.02), (175.0, 0.0)):
        i = int(np.argmin(np.abs(prof.x_m - x)))
        assert prof.grade[i] == pytest.approx(g)


def test_critical_distance_mode_has_no_cruise():
    drv = DriverModel(2.5)
    d = critical_distance_m(60 * KPH, drv)
    prof = synthesize_route([Segment.kph(d, 60)], drv, dt_s=0.01)
    # The plateau is reached (to within one sample) and held for no time at all.
    assert prof.peak_speed_mps == pytest.approx(60 * KPH, abs=1e-3)
    at_peak = np.isclose(prof.v_mps, 60 * KPH, atol=1e-4)
    assert np.ptp(prof.t_s[at_peak]) < 0.1


def test_invalid_segments_are_refused():
    with pytest.raises(ValueError, match="length_m"):
        Segment(-1.0, 10.0)
    with pytest.raises(ValueError, match="speed_limit_mps"):
        Segment(10.0, 0.0)
    with pytest.raises(ValueError, match="dwell_s"):
        Segment(10.0, 10.0, dwell_s=5.0)
    with pytest.raises(ValueError, match="at least one segment"):
        synthesize_route([], DriverModel(2.0))


def test_grade_breaks_can_be_samples():
    # With sample_grade_breaks every grade change is a sample, so no step straddles one;
    # the profile is otherwise the same trajectory (same end time and distance).
    segs = [Segment(137.3, 15.0, grade=0.04), Segment(211.9, 15.0, grade=-0.03),
            Segment(90.0, 9.0, grade=0.01)]  # fmt: skip
    drv = DriverModel(2.5)
    plain = synthesize_route(segs, drv, dt_s=0.1)
    with_breaks = synthesize_route(segs, drv, dt_s=0.1, sample_grade_breaks=True)
    for x in (137.3, 137.3 + 211.9):
        assert np.min(np.abs(with_breaks.x_m - x)) < 1e-9
    assert with_breaks.duration_s == pytest.approx(plain.duration_s, abs=1e-12)
    assert with_breaks.distance_m == pytest.approx(plain.distance_m, abs=1e-9)
    rise = np.diff(with_breaks.elevation_m) / np.diff(with_breaks.x_m).clip(1e-12)
    moving = np.diff(with_breaks.x_m) > 1e-6
    # Every moving step lies on a single grade piece: its climb rate is one of the three
    # pieces' sin(atan(grade)), never a mix.
    pieces = np.array([0.04, -0.03, 0.01]) / np.sqrt(1 + np.array([0.04, -0.03, 0.01]) ** 2)
    nearest = np.min(np.abs(rise[moving][:, None] - pieces[None, :]), axis=1)
    assert nearest.max() < 1e-9


# One stop-to-stop part: length m, limit km/h, dwell s at its stop, grade.
stop_part_st = st.tuples(
    st.floats(5.0, 900.0), st.floats(20.0, 90.0), st.floats(0.0, 30.0), st.floats(-0.08, 0.08)
)


@settings(max_examples=40, deadline=None)
@given(
    parts=st.lists(stop_part_st, min_size=2, max_size=5),
    accel=st.floats(1.0, 3.5),
)
def test_restarted_grid_samples_each_stop_to_stop_part_as_if_alone(parts, accel):
    """A stop brings the vehicle to rest and the plan never looks past it (module
    docstring of app/synthesis/route_profile.py), so with the grid restarted at each stop a
    part's samples are those of the part synthesized on its own (to rounding)."""
    driver = DriverModel(accel)
    alone = []
    segs = []
    for i, (length, kph, dwell, grade) in enumerate(parts):
        last = i == len(parts) - 1
        seg = [Segment(length, kph * KPH, grade=grade), Segment(length / 3, 30 * KPH,
               grade=-grade, stop_at_end=not last, dwell_s=0.0 if last else dwell)]  # fmt: skip
        segs += seg
        alone.append(synthesize_route(seg, driver, sample_grade_breaks=True))
    whole = synthesize_route(segs, driver, sample_grade_breaks=True, restart_grid_at_stops=True)
    starts = whole.meta["section_start_s"]
    assert len(starts) == len(parts)
    idx = np.append(np.searchsorted(whole.t_s, starts - 1e-9), whole.t_s.size - 1)
    for k, part in enumerate(alone):
        t = whole.t_s[idx[k] : idx[k + 1] + 1] - starts[k]
        assert t.size == part.t_s.size
        np.testing.assert_allclose(t, part.t_s, atol=1e-9)
        np.testing.assert_allclose(whole.v_mps[idx[k] : idx[k + 1] + 1], part.v_mps, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    parts=st.lists(stop_part_st, min_size=1, max_size=4),
    accel=st.floats(1.0, 3.5),
)
def test_thinned_steady_pieces_keep_every_step_energy_and_refill_to_the_grid(parts, accel):
    """``thin_steady_pieces`` drops the grid points inside cruises and dwells (same speed,
    zero acceleration, one grade between the kept points), so the predictive energy and
    the full-model terminal energy over the thinned samples are those over the full grid
    (to rounding), and ``refill_grid`` gives back the full grid's samples."""
    from app.energy import evaluate, load_vehicle
    from app.routing.router import predictive_energy_j
    from app.synthesis import refill_grid

    driver = DriverModel(accel)
    segs = []
    for i, (length, kph, dwell, grade) in enumerate(parts):
        last = i == len(parts) - 1
        segs += [Segment(length, kph * KPH, grade_profile=((0.0, grade), (length / 2, -grade))),
                 Segment(length / 3, 30 * KPH, grade=grade / 2, stop_at_end=not last,
                         dwell_s=0.0 if last else dwell)]  # fmt: skip
    kw = {"sample_grade_breaks": True, "restart_grid_at_stops": True}
    full = synthesize_route(segs, driver, **kw)
    thin = synthesize_route(segs, driver, thin_steady_pieces=True, **kw)
    veh = load_vehicle("leaf-2013")
    assert predictive_energy_j(thin, veh) == pytest.approx(
        predictive_energy_j(full, veh), rel=1e-9, abs=1e-6
    )
    assert evaluate(thin, veh).terminal_j == pytest.approx(
        evaluate(full, veh).terminal_j, rel=1e-9, abs=1e-6
    )
    assert thin.duration_s == pytest.approx(full.duration_s, abs=1e-12)
    # Refilled part by part (each part's grid starts at its own start), the full grid.
    starts = thin.meta["section_start_s"]
    idx_t = np.append(np.searchsorted(thin.t_s, starts - 1e-9), thin.t_s.size - 1)
    idx_f = np.append(np.searchsorted(full.t_s, starts - 1e-9), full.t_s.size - 1)
    for k in range(len(starts)):
        st_, sf = slice(idx_t[k], idx_t[k + 1] + 1), slice(idx_f[k], idx_f[k + 1] + 1)
        arrays = (thin.t_s, thin.x_m, thin.v_mps, thin.a_mps2, thin.grade, thin.elevation_m)
        got = refill_grid(*(arr[st_] for arr in arrays), 0.1)
        want = (full.t_s, full.x_m, full.v_mps, full.a_mps2, full.grade, full.elevation_m)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g, w[sf], atol=1e-8)


@settings(max_examples=80, deadline=None)
@given(
    pieces=st.lists(st.tuples(st.floats(0.01, 400.0), st.booleans()), min_size=1, max_size=12),
    restarts=st.lists(st.floats(0.0, 1.0), max_size=4),
    dt=st.sampled_from([0.1, 0.37, 1.0]),
)
def test_thinned_grid_is_the_full_grid_less_the_steady_points(pieces, restarts, dt):
    """The thinned samples are exactly (the same floats) the full restarting grid less
    every grid point that lies, with both its neighbours, in one steady piece (the rule
    of ``Trajectory.sample``), though the thinned grid is made without the full one."""
    from app.synthesis.trajectory import Trajectory

    dur = np.array([d for d, _ in pieces])
    steady = np.array([s for _, s in pieces])
    traj = Trajectory(v_start_mps=10.0)  # steady: cruising; else a gentle jerk piece
    traj.extend_arrays(dur, np.zeros(dur.size), np.where(steady, 0.0, 1e-4))
    total = float(dur.sum())
    restart_t = np.sort(np.asarray(restarts) * total)
    full = traj.sample(dt, restart_t_s=restart_t)[0]
    thin = traj.sample(dt, restart_t_s=restart_t, thin_steady_pieces=True)[0]
    t0 = traj.arrays()["t0"]
    piece = np.clip(np.searchsorted(t0, full, side="right") - 1, 0, t0.size - 1)
    mid = piece[1:-1]
    inner = np.concatenate(([False], (mid == piece[:-2]) & (mid == piece[2:]) & steady[mid],
                            [False]))  # fmt: skip
    np.testing.assert_array_equal(thin, full[~inner])


def test_thinning_drops_most_cruise_samples():
    # 1 km at 50 km/h from rest to rest: ~72 s of cruise, so ~700 of ~1000 grid points
    # lie inside the cruise; thinning keeps its two ends.
    segs = [Segment.kph(1000.0, 50.0)]
    full = synthesize_route(segs, DriverModel(2.5))
    thin = synthesize_route(segs, DriverModel(2.5), thin_steady_pieces=True)
    assert thin.t_s.size < 0.35 * full.t_s.size
    assert np.count_nonzero((thin.a_mps2 == 0) & (thin.v_mps > 1)) == 2


def test_a_dwell_stands_still_and_costs_only_the_accessory_load():
    # After braking to rest the pieces' running speed sum leaves ~1e-15 m/s; a dwell at
    # that "speed" on a 6 % grade was charged the motor's spinning loss (C = 654 W for
    # the Leaf) and its holding torque, ~180 W in all, while it stood. At rest the
    # powertrain draws the accessory load only (app/energy/powertrain.py).
    from app.energy import evaluate, load_vehicle

    leaf = load_vehicle("leaf-2013")
    segs = [Segment.kph(133.7, 37.3, grade=0.06),
            Segment.kph(66.85, 22.38, grade=0.06, stop_at_end=True, dwell_s=25.0),
            Segment.kph(300.0, 50.0, grade=0.06)]  # fmt: skip
    prof = synthesize_route(segs, DriverModel(2.5))
    res = evaluate(prof, leaf)
    standing = np.flatnonzero((prof.v_mps[1:] == 0.0) & (prof.v_mps[:-1] == 0.0))
    assert res.steps.dt_s[standing].sum() == pytest.approx(25.0, abs=0.2)
    np.testing.assert_allclose(res.trace.terminal_w[standing], leaf.accessory_w, rtol=1e-12)

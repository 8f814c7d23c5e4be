"""Vehicle-feasible synthesis (app/synthesis/capping.py, app/energy/traction.py).

Facts checked:

* at full power the Leaf model reaches 60 mph in 10.2 s from rest: Car and Driver's
  instrumented test of the 2013 Leaf (10.2 s; their 2016 Leaf test, 10.4 s, "lagged
  0.2 second behind the last Leaf we tested, in 2013");
* on a long climb it cannot take at the limit, the speed falls to where the powertrain
  is at its limit, and stays there: the full model's motor demand there is the
  envelope (80 kW at that speed for the Leaf), within the cap's margin;
* a wish the vehicle can follow comes back unchanged, piece for piece;
* braking harder than regeneration can take is friction braking, not infeasibility;
* a grade steeper than the vehicle can start on is a stall: that part is the wish and
  the full model says it cannot be followed;
* for any plan, grade and driver, the capped profile is one the full model finds
  feasible, never ahead of the wish at any place, the same length, and at rest at the end.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.energy import evaluate, load_vehicle
from app.energy.powertrain import motor_envelope_w, run_powertrain
from app.energy.traction import traction_limits
from app.synthesis import DriverModel, Segment, synthesize_route

MPH_60 = 60 * 1.609344 / 3.6


def _capped(name: str, segments, accel: float, **kw):
    veh = load_vehicle(name)
    driver = DriverModel(accel)
    wish = synthesize_route(segments, driver, **kw)
    capped = synthesize_route(segments, driver, traction=traction_limits(veh), **kw)
    return veh, wish, capped


def test_full_power_launch_matches_the_published_leaf_acceleration():
    # A driver asking for 8 m/s² gets what the Leaf has.
    _, _, p = _capped("leaf-2013", [Segment.kph(3000, 130)], 8.0)
    t_60 = float(np.interp(MPH_60, p.v_mps[p.x_m < 1000], p.t_s[p.x_m < 1000]))
    assert t_60 == pytest.approx(10.2, abs=0.4)
    assert p.meta["limited_s"] > 9.0


def test_speed_falls_to_what_the_power_sustains_on_a_long_climb():
    veh, wish, p = _capped(
        "leaf-2013", [Segment.kph(500, 90), Segment.kph(2500, 90, grade=0.25)], 2.5
    )
    on_climb = (p.x_m > 2000) & (p.x_m < 2700)
    v = p.v_mps[on_climb]
    assert wish.v_mps[(wish.x_m > 2000) & (wish.x_m < 2700)].min() == pytest.approx(25.0)
    # Settled: the same speed all along, well below the 90 km/h wished.
    assert np.ptp(v) < 0.05
    assert v.mean() * 3.6 < 75
    lim = traction_limits(veh)
    assert v.mean() == pytest.approx(float(lim.top_speed_mps(0.25)), abs=0.05)
    # There, the motor works at its envelope (the Leaf's 80 kW above its base speed).
    res = evaluate(p, veh)
    steps = res.steps
    mask = (steps.v_mps > v.min()) & (steps.grade > 0.24) & (np.abs(steps.a_mps2) < 1e-3)
    w_m = veh.final_drive_ratio * steps.v_mps[mask] / veh.glider.wheel_radius_m
    share = res.trace.motor_mech_w[mask] / motor_envelope_w(veh.motor, w_m)
    assert share == pytest.approx(np.ones(share.size), abs=0.01)
    assert motor_envelope_w(veh.motor, w_m).max() == pytest.approx(80_000.0)
    assert res.feasible


def test_a_wish_the_vehicle_can_follow_is_unchanged():
    segs = [Segment.kph(800, 50, stop_at_end=True, dwell_s=5.0), Segment.kph(600, 30, grade=0.03)]
    _, wish, p = _capped("bolt-2017", segs, 1.5)
    assert p.meta["limited_s"] == 0.0
    for name in ("t_s", "x_m", "v_mps", "a_mps2", "grade"):
        np.testing.assert_array_equal(getattr(p, name), getattr(wish, name))


def test_braking_beyond_regeneration_is_friction_not_infeasibility():
    # 3.5 m/s² from 110 km/h down a 10 % grade: far beyond the Leaf's 63.5 kW regeneration.
    veh, _, p = _capped("leaf-2013", [Segment.kph(2000, 110, grade=-0.10)], 3.5)
    res = evaluate(p, veh)
    assert res.feasible, res.message
    assert res.friction_brake_j < -100e3


def test_a_grade_beyond_hill_holding_is_a_stall():
    veh = load_vehicle("zoe-2022")
    lim = traction_limits(veh)
    # The Zoe's force at standstill (245 N·m through 9.32:1 and 0.92) holds about 45 %.
    assert float(lim.top_speed_mps(0.40)) > 0.0
    assert float(lim.top_speed_mps(0.50)) == 0.0
    segs = [Segment.kph(300, 50, stop_at_end=True), Segment.kph(200, 30, grade=0.55)]
    _, wish, p = _capped("zoe-2022", segs, 2.5)
    ((stall_x, stall_grade),) = p.meta["stalls"]
    assert stall_x == pytest.approx(300.0, abs=1.0)
    assert stall_grade == 0.55
    res = evaluate(p, veh)
    assert not res.feasible
    # The first part, on level road, is driven; the stalled one is the wish.
    part = p.x_m >= 300.0
    assert p.duration_s - p.t_s[part][0] == pytest.approx(
        wish.duration_s - wish.t_s[wish.x_m >= 300.0][0], rel=1e-9
    )


def test_table_is_what_the_full_model_allows():
    veh = load_vehicle("leaf-2013")
    lim = traction_limits(veh)
    v = np.array([2.0, 8.0, 15.0, 25.0, 35.0])
    f = lim.force_n(v)
    assert not np.any(run_powertrain(v, f, veh).over_motor | run_powertrain(v, f, veh).over_battery)
    over = run_powertrain(v, f / 0.99, veh)  # 1 % more is beyond the motor or the battery
    assert np.all(over.over_motor | over.over_battery)


_segments = st.lists(
    st.builds(
        Segment,
        length_m=st.floats(20.0, 800.0),
        speed_limit_mps=st.floats(20 / 3.6, 130 / 3.6),
        grade=st.floats(-0.3, 0.3),
        stop_at_end=st.booleans(),
    ),
    min_size=1,
    max_size=6,
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    segments=_segments,
    accel=st.floats(1.0, 4.0),
    name=st.sampled_from(["leaf-2013", "zoe-2022", "bolt-2017"]),
)
def test_capped_profiles_are_feasible_and_never_ahead_of_the_wish(segments, accel, name):
    veh, wish, p = _capped(name, segments, accel, sample_grade_breaks=True)
    assert p.distance_m == pytest.approx(wish.distance_m, abs=1e-6)
    assert p.duration_s >= wish.duration_s - 1e-9
    assert p.v_mps[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(p.t_s) > 0)
    # Never faster than the wish at the same place (against the wish sampled every 2 ms).
    fine = synthesize_route(segments, DriverModel(accel), dt_s=0.002)
    assert np.all(p.v_mps <= np.interp(p.x_m, fine.x_m, fine.v_mps) + 1e-4)
    res = evaluate(p, veh)
    if not p.meta["stalls"]:
        assert res.feasible, res.message


def test_compiled_limits_are_the_numpy_methods():
    """The compiled twins the router's transition loop reads (limits.max_forces_n,
    top_speeds_mps on TractionLimits.tables()) give TractionLimits.force_n and
    top_speed_mps bit for bit, on the Leaf and the Zoe, at the table's own speeds and
    grades, between them and beyond them (np.interp's arithmetic, not a re-derivation)."""
    from app.synthesis.capping import max_forces_n, top_speeds_mps

    rng = np.random.default_rng(3)
    for name in ("leaf-2013", "zoe-2022"):
        lim = traction_limits(load_vehicle(name))
        speeds, forces, top_g, top_v = lim.tables()
        v = np.concatenate((speeds[::7], rng.uniform(0, 1.5 * speeds[-1], 5000), [0.0]))
        out = np.empty(v.size)
        max_forces_n(v, speeds, forces, out)
        assert np.array_equal(out, lim.force_n(v)), name
        g = np.concatenate((top_g[::50], rng.uniform(-1.2, 1.2, 5000)))
        out = np.empty(g.size)
        top_speeds_mps(g, top_g, top_v, out)
        assert np.array_equal(out, lim.top_speed_mps(g)), name

"""The Calibrated Hill Model reproduces the thesis's mode figures (docs/model.md §1).

Expected numbers are those docs/model.md recomputed from the restored equations,
with the thesis's own figures (Moniot 2017, ch. 1) in the comments.
"""

from __future__ import annotations

import pytest

from app.synthesis import (
    DriverModel,
    Segment,
    UnreachableDurationError,
    accel_pieces,
    critical_distance_m,
    mode_duration_s,
    solve_cruise_speed,
    synthesize_mode,
    synthesize_route,
    transition_distance_m,
    transition_duration_s,
)

KPH = 1 / 3.6
CALM, BRISK, AGGRESSIVE = DriverModel(1.5), DriverModel(2.5), DriverModel(3.5)


def test_constants_peak_jerk_and_full_accel_threshold():
    # Thesis: a = 1.5 m/s² gives jerks of 0.75 m/s³ (k = 0.5 s⁻¹); docs/model.md: the
    # peak develops only for speed changes ≥ a(1+1/n)/(2k) = 6.5 m/s at 1.5 m/s².
    assert CALM.peak_jerk_mps3 == pytest.approx(0.75)
    assert CALM.full_accel_speed_change_mps == pytest.approx(6.5)


def test_region_durations_of_an_acceleration():
    # docs/model.md §1 table: R1 lasts 1/k = 2 s, R3 1/(nk) ≈ 6.67 s; R2 fills the rest.
    (t1, _, j1), (t2, a2, j2), (t3, _, j3) = accel_pieces(25.0, CALM)
    assert t1 == pytest.approx(2.0)
    assert t3 == pytest.approx(1 / (0.3 * 0.5))
    assert t2 == pytest.approx((25.0 - 6.5) / 1.5)
    assert (j1, a2, j2, j3) == pytest.approx((0.75, 1.5, 0.0, -0.3 * 0.75))


def test_zero_to_90_kph_at_calm_acceleration():
    # docs/model.md §1: 0 → 90 km/h at 1.5 m/s² takes 21.0 s and 289.1 m.
    assert transition_duration_s(0.0, 90 * KPH, CALM) == pytest.approx(21.0, abs=1e-9)
    assert transition_distance_m(0.0, 90 * KPH, CALM) == pytest.approx(289.14, abs=0.01)


def test_critical_distance_and_mode_times_across_drivers():
    # docs/model.md §1: critical distance of 0→90→0 at 1.5 m/s² is 578.3 m (thesis
    # 0.58 km) and 42.0 s (thesis 42.2 s; its ~0.2 s excess looks like a 0.1 s
    # step). Over the same distance, 2.5 and 3.5 m/s² take 35.5 s and 32.7 s
    # (thesis 35.7, 32.9).
    d = critical_distance_m(90 * KPH, CALM)
    assert d == pytest.approx(578.3, abs=0.05)
    times = [synthesize_mode(d, 90 * KPH, drv).duration_s for drv in (CALM, BRISK, AGGRESSIVE)]
    assert times == pytest.approx([42.0, 35.5, 32.7], abs=0.05)
    for drv in (CALM, BRISK, AGGRESSIVE):
        assert synthesize_mode(d, 90 * KPH, drv).peak_speed_mps == pytest.approx(25.0)


def test_constrained_comparison_of_thesis_section_1_7():
    # docs/model.md §1: the calm mode at its critical distance for 72.4 km/h gives
    # d = 398.66 m, T = 35.482 s. Solving the cruise speed for the same d and T:
    # 53.1 km/h at 2.5 (thesis 53.1) and 50.05 at 3.5 (thesis 49.9); time-RMS
    # speeds 47.2 / 44.2 / 43.4 km/h (thesis 47.0 / 43.8 / 43.0).
    d = critical_distance_m(72.4 * KPH, CALM)
    t = mode_duration_s(d, 72.4 * KPH, CALM)
    assert d == pytest.approx(398.66, abs=0.005)
    assert t == pytest.approx(35.482, abs=0.001)
    expected_vc = [72.4, 53.1, 50.05]
    expected_rms = [47.2, 44.2, 43.4]
    for drv, vc_kph, rms_kph in zip(
        (CALM, BRISK, AGGRESSIVE), expected_vc, expected_rms, strict=False
    ):
        vc = solve_cruise_speed(d, t, drv)
        assert vc / KPH == pytest.approx(vc_kph, abs=0.05)
        prof = synthesize_mode(d, vc, drv)
        assert prof.duration_s == pytest.approx(t, abs=1e-6)
        assert prof.distance_m == pytest.approx(d, abs=1e-6)
        assert prof.rms_speed_mps / KPH == pytest.approx(rms_kph, abs=0.1)


def test_unreachable_duration_states_the_minimum():
    # The 1.5 m/s² mode over 398.66 m cannot be faster than its critical-speed
    # mode, 35.482 s (docs/model.md §1); asking for 30 s is refused with that minimum.
    d = critical_distance_m(72.4 * KPH, CALM)
    with pytest.raises(UnreachableDurationError) as info:
        solve_cruise_speed(d, 30.0, CALM)
    assert info.value.min_duration_s == pytest.approx(35.482, abs=0.001)
    assert "shortest achievable is 35.48" in str(info.value)


def test_speed_limit_caps_the_constrained_cruise():
    # With a 50 km/h limit the 398.66 m mode at 2.5 m/s² cannot reach 53.1 km/h,
    # which 35.482 s would need; the minimum is the 50 km/h mode's own duration.
    d = critical_distance_m(72.4 * KPH, CALM)
    with pytest.raises(UnreachableDurationError) as info:
        solve_cruise_speed(d, 35.482, BRISK, max_cruise_mps=50 * KPH)
    assert info.value.min_duration_s == pytest.approx(mode_duration_s(d, 50 * KPH, BRISK))


def test_short_distance_lowers_the_plateau_to_fit_exactly():
    # Half the critical distance of 0→90→0: the plateau drops below 90 km/h,
    # there is no cruise, and the mode still covers the distance exactly.
    d = 0.5 * critical_distance_m(90 * KPH, CALM)
    prof = synthesize_mode(d, 90 * KPH, CALM)
    assert prof.distance_m == pytest.approx(d, abs=1e-6)
    assert prof.peak_speed_mps < 90 * KPH
    assert critical_distance_m(prof.peak_speed_mps, CALM) == pytest.approx(d, abs=1e-4)


def test_small_speed_change_lowers_the_peak_acceleration():
    # Δv = 2 m/s < 6.5 m/s at 1.5 m/s²: no R2, and the peak is
    # a' = sqrt(2·J·Δv·n/(1+n)) = sqrt(2·0.75·2·0.3/1.3) = 0.832 m/s² (docs/model.md §1).
    pieces = accel_pieces(2.0, CALM)
    peak = max(a0 + j * tau for tau, a0, j in pieces)
    assert peak == pytest.approx((2 * 0.75 * 2 * 0.3 / 1.3) ** 0.5)
    prof = synthesize_route([Segment.kph(200.0, 2.0 / KPH)], CALM)
    # Sampled at 0.1 s, the peak is seen within one step of jerk (0.075 m/s²).
    assert peak - 0.075 <= prof.a_mps2.max() <= peak + 1e-12
    assert prof.peak_speed_mps == pytest.approx(2.0)


def test_trapezoid_and_hill_variants():
    # Trapezoid (infinite jerk): 0→25 m/s at 1.5 m/s² takes 25/1.5 = 16.67 s.
    # Hill (n = 1): R1 and R3 both last 2 s, R2 (25 − 3)/1.5 s: 18.67 s in all.
    assert transition_duration_s(0, 25.0, DriverModel.trapezoid(1.5)) == pytest.approx(25 / 1.5)
    assert transition_duration_s(0, 25.0, DriverModel.hill(1.5)) == pytest.approx(4 + 22 / 1.5)

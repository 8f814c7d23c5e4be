"""The fast route synthesis against a straightforward reference of the same definitions.

``synthesize_route`` solves plateaus in closed form (or by Newton's method),
builds the pieces of all runs at once and samples them with numpy lookups
turned the short way round. The reference here is the plain version of each
step: every plateau by Brent's method on the needed distance, the plan as the
work-queue fixed point, the pieces from ``accel_pieces`` / ``decel_pieces``
integrated one by one, the break times by bisection on the first passage, and
every sample and grade looked up with ``searchsorted``. Both must agree to
~1e-9: the plans are the same greatest feasible fixed point and the samples
are the same closed-form polynomials at the same times.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from scipy.optimize import brentq

from app.synthesis import (
    DriverModel,
    Segment,
    accel_pieces,
    decel_pieces,
    max_plateau_mps,
    plan_plateaus,
    synthesize_route,
    transition_distance_m,
)
from app.synthesis.hill import SNAP_MPS, pieces_distance_m
from app.synthesis.trajectory import END_TOL_M

DRIVERS = [
    DriverModel(1.5),
    DriverModel(2.5),
    DriverModel(3.5),
    DriverModel.hill(2.0),
    DriverModel.trapezoid(1.2),
]


# ----------------------------------------------------------------------------- reference
def ref_max_plateau(v_before, v_after, length, cap, driver):
    """max_plateau_mps by Brent's method on the whole bracket (the documented definition)."""
    lo = min(v_before, v_after, cap)

    def needed(p):
        return transition_distance_m(v_before, p, driver) + transition_distance_m(
            v_after, p, driver
        )

    if needed(cap) <= length:
        return cap
    if length <= 0.0:
        return lo
    lo = float(brentq(lambda p: needed(p) - length, lo, cap, xtol=1e-10, rtol=1e-13))
    while needed(lo) > length:
        lo = max(lo - 1e-10 - 1e-13 * lo, min(v_before, v_after, cap))
    close = [
        v
        for v in (v_before, v_after)
        if abs(v - lo) < SNAP_MPS and v <= cap and needed(v) <= length
    ]
    return max(close) if close else lo


def ref_plan(lengths, limits, stops, driver):
    n = len(lengths)
    plateau = list(limits)
    linked = [not stops[i] for i in range(n - 1)]
    queue, queued = deque(range(n)), [True] * n
    while queue:
        i = queue.popleft()
        queued[i] = False
        before = plateau[i - 1] if i > 0 and linked[i - 1] else 0.0
        after = plateau[i + 1] if i < n - 1 and linked[i] else 0.0
        best = ref_max_plateau(before, after, lengths[i], plateau[i], driver)
        if best < plateau[i]:
            plateau[i] = best
            for nb in (i - 1, i + 1):
                if 0 <= nb < n and linked[min(i, nb)] and not queued[nb]:
                    queue.append(nb)
                    queued[nb] = True
    return plateau


def ref_runs(segments):
    runs = []
    for s in segments:
        if runs and not runs[-1][2] and runs[-1][1] == s.speed_limit_mps:
            runs[-1] = (runs[-1][0] + s.length_m, s.speed_limit_mps, s.stop_at_end, s.dwell_s)
        else:
            runs.append((s.length_m, s.speed_limit_mps, s.stop_at_end, s.dwell_s))
    return runs


def ref_pieces(runs, plateau, driver):
    pieces = []
    n = len(runs)
    for i, (length, _, stop, dwell) in enumerate(runs):
        p = plateau[i]
        v_in = min(plateau[i - 1], p) if i > 0 and not runs[i - 1][2] else 0.0
        v_out = min(plateau[i + 1], p) if i < n - 1 and not stop else 0.0
        up, down = accel_pieces(p - v_in, driver), decel_pieces(p - v_out, driver)
        cruise_m = length - pieces_distance_m(v_in, up)[0] - pieces_distance_m(p, down)[0]
        pieces += up
        if cruise_m > 0.0 and p > 0.0:
            pieces.append((cruise_m / p, 0.0, 0.0))
        pieces += down
        if stop and dwell > 0:
            pieces.append((dwell, 0.0, 0.0))
    return [q for q in pieces if q[0] > 0.0]


def ref_break_time(t0, x0, v0, a0, j, dur, x):
    """First passage at distance x; a distance within END_TOL_M of a piece's end is that end."""
    x_end = x0 + v0 * dur + 0.5 * a0 * dur**2 + j * dur**3 / 6.0
    tol = END_TOL_M + 1e-13 * abs(x)
    i = min(int(np.searchsorted(x_end, x - tol, side="left")), len(dur) - 1)
    if x_end[i] <= x + tol:
        return t0[i] + dur[i]
    lo, hi = 0.0, dur[i]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if x0[i] + v0[i] * mid + 0.5 * a0[i] * mid**2 + j[i] * mid**3 / 6.0 < x:
            lo = mid
        else:
            hi = mid
    return t0[i] + 0.5 * (lo + hi)


def ref_profile(segments, driver, dt, breaks, values):
    """synthesize_route(..., sample_grade_breaks=True) the straightforward way."""
    runs = ref_runs(segments)
    plateau = ref_plan([r[0] for r in runs], [r[1] for r in runs], [r[2] for r in runs], driver)
    dur, a0, j = (np.array(c) for c in zip(*ref_pieces(runs, plateau, driver), strict=True))
    dv = a0 * dur + 0.5 * j * dur**2
    v0 = np.concatenate(([0.0], np.cumsum(dv)[:-1]))
    x1 = np.cumsum(v0 * dur + 0.5 * a0 * dur**2 + j * dur**3 / 6.0)
    x0 = np.concatenate(([0.0], x1[:-1]))
    t0 = np.concatenate(([0.0], np.cumsum(dur)[:-1]))
    total = t0[-1] + dur[-1]
    t = np.arange(int(np.floor(total / dt + 1e-9)) + 1) * dt
    t = np.append(t, total) if total - t[-1] > 1e-9 * max(1.0, total) else np.append(t[:-1], total)
    xs = [b for b in breaks if 1e-9 < b < x1[-1] - 1e-9]
    extra = [ref_break_time(t0, x0, v0, a0, j, dur, b) for b in xs]
    t = np.sort(np.concatenate((t, extra)))
    t = t[np.concatenate(([True], np.diff(t) > 1e-9))]
    i = np.clip(np.searchsorted(t0, t, side="right") - 1, 0, dur.size - 1)
    tau = np.minimum(t - t0[i], dur[i])
    x = x0[i] + v0[i] * tau + 0.5 * a0[i] * tau**2 + j[i] * tau**3 / 6.0
    v = np.maximum(v0[i] + a0[i] * tau + 0.5 * j[i] * tau**2, 0.0)
    gi = np.clip(np.searchsorted(breaks, x, side="right") - 1, 0, len(values) - 1)
    return plateau, t, x, v, values[gi]


# ----------------------------------------------------------------------------- plans
def random_plan(rng: np.random.Generator, n: int) -> list[Segment]:
    """Road-like plans with the awkward cases mixed in: zero and very short lengths,
    repeated limits (merged runs), walking speeds, stops with and without dwell."""
    segs = []
    for _ in range(n):
        kind = rng.random()
        length = (
            0.0 if kind < 0.05
            else rng.uniform(0.0, 15.0) if kind < 0.35
            else rng.uniform(15.0, 120.0) if kind < 0.8
            else rng.uniform(120.0, 1500.0)
        )  # fmt: skip
        kph = rng.choice([3.0, 20.0, 30.0, 50.0, 50.0, 70.0, 90.0, 130.0, rng.uniform(5.0, 140.0)])
        stop = bool(rng.random() < 0.12)
        dwell = float(rng.choice([0.0, 8.0, 25.0])) if stop else 0.0
        segs.append(
            Segment.kph(length, kph, grade=rng.uniform(-0.1, 0.1), stop_at_end=stop, dwell_s=dwell)
        )
    if sum(s.length_m for s in segs) <= 1.0:
        segs.append(Segment.kph(200.0, 50.0))
    return segs


@pytest.mark.parametrize("driver", DRIVERS, ids=lambda d: f"{d.max_accel_mps2}-{d.taper_ratio}")
def test_fast_synthesis_matches_the_reference(driver):
    rng = np.random.default_rng(2024)
    for _ in range(40):
        segs = random_plan(rng, int(rng.integers(1, 40)))
        starts = np.concatenate(([0.0], np.cumsum([s.length_m for s in segs])[:-1]))
        grades = np.array([s.grade for s in segs])
        prof = synthesize_route(
            segs, driver, dt_s=0.1, grade_breaks_m=starts, grade_values=grades,
            sample_grade_breaks=True,
        )  # fmt: skip
        plateau, t, x, v, g = ref_profile(segs, driver, 0.1, starts, grades)
        assert prof.meta["plateau_mps"] == pytest.approx(plateau, rel=1e-9, abs=1e-9)
        assert prof.t_s.shape == t.shape
        length = sum(s.length_m for s in segs)
        np.testing.assert_allclose(prof.t_s, t, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(prof.x_m, x, rtol=0, atol=1e-9 * max(1.0, length))
        np.testing.assert_allclose(prof.v_mps, v, rtol=1e-9, atol=1e-9)
        # At a sample on a grade break either side's grade is right (the height is
        # continuous there); everywhere else the grade is the same piece's.
        off_break = np.min(np.abs(x[:, None] - starts[None, :]), axis=1) > 1e-6
        np.testing.assert_array_equal(prof.grade[off_break], g[off_break])


@pytest.mark.parametrize("driver", DRIVERS, ids=lambda d: f"{d.max_accel_mps2}-{d.taper_ratio}")
def test_plans_match_the_reference_plan(driver):
    rng = np.random.default_rng(99)
    for _ in range(60):
        segs = random_plan(rng, int(rng.integers(1, 60)))
        ref = ref_plan(
            [s.length_m for s in segs],
            [s.speed_limit_mps for s in segs],
            [s.stop_at_end for s in segs],
            driver,
        )
        assert plan_plateaus(segs, driver) == pytest.approx(ref, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("driver", DRIVERS, ids=lambda d: f"{d.max_accel_mps2}-{d.taper_ratio}")
def test_max_plateau_is_the_highest_that_fits(driver):
    # Every branch: one transition (neighbours at or above the result), both
    # neighbours at one speed, both transitions at full or reduced acceleration,
    # neighbours a hair apart, and lengths from 1e-12 m to beyond the critical distance.
    rng = np.random.default_rng(5)
    for _ in range(3000):
        cap = rng.uniform(0.3, 40.0)
        vb = float(rng.choice([0.0, rng.uniform(0.0, 45.0), cap * rng.uniform(0.5, 1.0)]))
        va = float(rng.choice([0.0, rng.uniform(0.0, 45.0), vb, vb + rng.normal() * 1e-7]))
        va = max(va, 0.0)
        full = transition_distance_m(vb, cap, driver) + transition_distance_m(va, cap, driver)
        length = float(rng.choice([full * rng.uniform(0.0, 1.0) ** 3, 10 ** rng.uniform(-12, 3)]))
        got = max_plateau_mps(vb, va, length, cap, driver)
        assert got == pytest.approx(ref_max_plateau(vb, va, length, cap, driver), abs=1e-9)
        need = transition_distance_m(vb, got, driver) + transition_distance_m(va, got, driver)
        assert need <= length or got == min(vb, va, cap)
        # Nothing higher fits (but for a plateau snapped down to a neighbour's speed).
        higher = got + 1e-8 + (SNAP_MPS if got in (vb, va) else 0.0)
        if higher <= cap:
            more = transition_distance_m(vb, higher, driver) + transition_distance_m(
                va, higher, driver
            )
            assert more > length or math.isclose(more, length, rel_tol=1e-12)


def test_plateau_bisection_is_the_plain_bisection():
    """max_plateaus_mps decides the bisection's steps far from the root from an estimate
    (hill._root_bracket); that must change no step: on 3000 random stretches (speeds
    0–35 m/s, some from or to rest, lengths 0–800 m, four drivers) it gives, float for
    float, the plain bisection to 1e-9 m/s written out here on hill's own distance."""
    from app.synthesis import hill

    rng = np.random.default_rng(4)
    n = 3000
    before = rng.uniform(0, 35, n) * (rng.random(n) > 0.2)
    after = rng.uniform(0, 35, n) * (rng.random(n) > 0.2)
    length = rng.uniform(0, 800, n)
    cap = rng.uniform(3, 36, n)
    for accel in (1.0, 2.0, 2.5, 3.5):
        driver = DriverModel(accel)
        k = hill._kinematics(driver)

        def need(b, f, p, k=k):
            return hill._distance(k, min(b, p), p) + hill._distance(k, min(f, p), p)

        got = hill.max_plateaus_mps(before, after, length, cap, driver)
        for i in range(n):
            b, f, d, top = before[i], after[i], length[i], cap[i]
            lo, hi = min(b, f, top), top
            if need(b, f, hi) <= d:
                lo = hi
            elif d > 0.0:
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if need(b, f, mid) <= d else (lo, mid)
                    if not hi - lo > 1e-9:
                        break
            for nb in (b, f):
                if abs(nb - lo) < hill.SNAP_MPS and nb <= top and need(b, f, nb) <= d:
                    lo = nb
            assert got[i] == lo, (accel, i)

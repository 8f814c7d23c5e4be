"""Kinematics of the Calibrated Hill Model (thesis ch. 1; docs/model.md §1).

A speed change is built from regions of piecewise-constant jerk. An
acceleration half (R1–R3) raises the speed from ``v_lo`` to ``v_hi``:

======  ==========  ==================================  ==============
region  jerk        duration                            speed gained
======  ==========  ==================================  ==============
R1      +J          a/J = 1/k                           a/(2k)
R2      0           what is left to reach v_hi          a·t2
R3      −n·J        a/(nJ) = 1/(nk)                     a/(2nk)
======  ==========  ==================================  ==============

with ``J = k·a``. A deceleration half (R5–R7) is the time mirror of the
acceleration half between the same speeds, ``v_dec(t) = v_acc(T − t)``, so
braking starts gently and ends sharply.

Everything here is scalar closed-form arithmetic on Python floats: a route has
tens of transitions, and each is evaluated many times while a route plan is
solved, where numpy's per-call overhead would dominate. The exceptions,
``_transition_arrays`` and the public :func:`transition_pieces`,
:func:`transition_distances_m` and :func:`launch_samples`, are the same arithmetic
over arrays: for all of a plan's segments at once, and for the router's weights of
every edge and turn of a region.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from app.synthesis._jit import numba

SNAP_MPS = 1e-6
"""Plateaus closer than this to a neighbouring speed are set equal to it (see max_plateau_mps)."""

# A piece of constant jerk: (duration_s, start acceleration m/s², jerk m/s³).
Piece = tuple[float, float, float]


@dataclass(frozen=True)
class DriverModel:
    """The driver: one parameter, the peak acceleration, plus the model's shape constants.

    Parameters
    ----------
    max_accel_mps2
        Peak acceleration ``a`` in m/s², used for both speeding up and braking
        (thesis: 1.5 calm, 2.5 brisk, 3.5 aggressive).
    jerk_ratio_per_s
        ``k`` in s⁻¹: the peak jerk is ``J = k·a`` (thesis: 0.5, so 1.5 m/s²
        gives 0.75 m/s³). ``math.inf`` gives the trapezoidal (constant
        acceleration) model.
    taper_ratio
        ``n``: the tapering regions R3/R5 use jerk ``n·J`` (calibrated 0.3;
        ``n = 1`` is the uncalibrated Hill model).
    """

    max_accel_mps2: float
    jerk_ratio_per_s: float = 0.5
    taper_ratio: float = 0.3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_accel_mps2) and self.max_accel_mps2 > 0):
            msg = f"max_accel_mps2 must be a positive number, got {self.max_accel_mps2!r}"
            raise ValueError(msg)
        if not self.jerk_ratio_per_s > 0:
            msg = f"jerk_ratio_per_s must be positive, got {self.jerk_ratio_per_s!r}"
            raise ValueError(msg)
        if not (math.isfinite(self.taper_ratio) and self.taper_ratio > 0):
            msg = f"taper_ratio must be a positive number, got {self.taper_ratio!r}"
            raise ValueError(msg)

    @classmethod
    def calibrated_hill(cls, max_accel_mps2: float) -> DriverModel:
        """The thesis's Calibrated Hill Model: k = 0.5 s⁻¹, n = 0.3."""
        return cls(max_accel_mps2)

    @classmethod
    def hill(cls, max_accel_mps2: float) -> DriverModel:
        """The uncalibrated Hill model: symmetric jerk (n = 1)."""
        return cls(max_accel_mps2, taper_ratio=1.0)

    @classmethod
    def trapezoid(cls, max_accel_mps2: float) -> DriverModel:
        """Constant acceleration with instantaneous jumps (infinite jerk)."""
        return cls(max_accel_mps2, jerk_ratio_per_s=math.inf)

    @property
    def peak_jerk_mps3(self) -> float:
        return self.jerk_ratio_per_s * self.max_accel_mps2

    @property
    def full_accel_speed_change_mps(self) -> float:
        """Smallest speed change in which the peak acceleration is reached (R2 of zero length).

        ``a·(1 + 1/n) / (2k)``: 6.5 m/s at 1.5 m/s² with the calibrated constants.
        """
        k, n = self.jerk_ratio_per_s, self.taper_ratio
        return self.max_accel_mps2 * (1.0 + 1.0 / n) / (2.0 * k)


class _Kinematics:
    """A driver's constants for the closed forms below, computed once per driver.

    Those :func:`_distance` uses are the very expressions :func:`accel_pieces`
    evaluates, so it gives the same floats as :func:`transition_distance_m` always
    did; the others serve the plateau solves (for the trapezoid, J = ∞, only the
    full-regime ones are meaningful, and only they are used).
    """

    __slots__ = (
        "a", "b0_const", "b1_const", "cubic_p", "cubic_q", "dv_full", "jerk", "n",
        "n_jerk", "one_plus_n", "peak2_per_dv", "sigma1", "sigma3", "t1", "t3", "two_jerk",
    )  # fmt: skip

    def __init__(self, driver: DriverModel) -> None:
        a, n, jerk = driver.max_accel_mps2, driver.taper_ratio, driver.peak_jerk_mps3
        self.a, self.n, self.jerk = a, n, jerk
        self.n_jerk = n * jerk
        self.two_jerk = 2.0 * jerk
        self.one_plus_n = 1.0 + n
        self.dv_full = driver.full_accel_speed_change_mps
        # Full regime (Δv ≥ dv_full): R1 and R3 last t1 and t3 whatever Δv; the
        # distance is b0(v_lo) + b1(v_lo)·t2 + a·t2²/2 with b0 = v_lo·(t1 + t3) +
        # b0_const the distance at t2 = 0 and b1 = v_lo + b1_const the speed left
        # to carry, where t2 is R2's duration.
        self.t1, self.t3 = a / jerk, a / (n * jerk)
        t1, t3 = self.t1, self.t3
        self.b0_const = 0.5 * a * t1 * t3 + a * t1 * t1 / 6.0 + a * t3 * t3 / 3.0
        self.b1_const = 0.5 * a * t1 + a * t3
        # Reduced regime (Δv < dv_full): with t1 = peak/J and t3 = peak/(nJ) the
        # distance is v_lo·peak·(1 + 1/n)/J + peak³·K/J², K = 1/6 + 1/(2n) + 1/(3n²):
        # a depressed cubic in the peak, peak³ + cubic_p·v_lo·peak − cubic_q·L = 0.
        big_k = 1.0 / 6.0 + 0.5 / n + 1.0 / (3.0 * n * n)
        self.cubic_p = (1.0 + 1.0 / n) * jerk / big_k
        self.cubic_q = jerk * jerk / big_k
        # The same as v_lo·sigma1·√Δv + sigma3·Δv^1.5 (peak = √(peak2_per_dv·Δv)), for slopes.
        self.peak2_per_dv = 2.0 * jerk * n / (1.0 + n)
        self.sigma1 = math.sqrt(self.peak2_per_dv) * (1.0 + 1.0 / n) / jerk
        self.sigma3 = self.peak2_per_dv**1.5 * big_k / (jerk * jerk)


@functools.lru_cache(maxsize=32)
def _kinematics(driver: DriverModel) -> _Kinematics:
    return _Kinematics(driver)


def _distance(k: _Kinematics, v_lo: float, v_hi: float) -> float:
    """:func:`transition_distance_m` on a driver's constants (the innermost call of planning)."""
    if v_hi <= v_lo:
        return 0.0
    # Closed form of pieces_distance_m(accel_pieces(...)). J·t1 = peak and
    # n·J·t3 = peak keep it finite for the trapezoid (J = ∞, t1 = t3 = 0).
    a = k.a
    dv = v_hi - v_lo
    if dv >= k.dv_full:
        peak, t2 = a, (dv - k.dv_full) / a
    else:
        peak, t2 = math.sqrt(k.two_jerk * dv * k.n / k.one_plus_n), 0.0
    t1 = peak / k.jerk
    t3 = peak / k.n_jerk
    v1 = v_lo + 0.5 * peak * t1
    v2 = v1 + peak * t2
    return (
        v_lo * t1 + peak * t1 * t1 / 6.0 + v1 * t2 + 0.5 * peak * t2 * t2
        + v2 * t3 + peak * t3 * t3 / 3.0
    )  # fmt: skip


def _transition_arrays(
    k: _Kinematics, v_lo: np.ndarray, v_hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Peak acceleration, the R1/R2/R3 durations and the distance of every speed-up
    ``v_lo → v_hi`` over arrays (durations and distance 0 where ``v_hi <= v_lo``), by
    :func:`_distance`'s and :func:`accel_pieces`'s expressions (the same floats); a
    slow-down is the time mirror of the speed-up between the same speeds."""
    v_lo, v_hi = np.broadcast_arrays(np.asarray(v_lo, dtype=np.float64),
                                     np.asarray(v_hi, dtype=np.float64))  # fmt: skip
    out = _pieces_of(np.ascontiguousarray(v_lo).ravel(), np.ascontiguousarray(v_hi).ravel(),
                     _constants(k))  # fmt: skip
    return tuple(q.reshape(v_lo.shape) for q in out)  # type: ignore[return-value]


def _constants(k: _Kinematics) -> np.ndarray:
    """The constants :func:`_piece` reads, in its order."""
    return np.array((k.a, k.n, k.jerk, k.n_jerk, k.two_jerk, k.one_plus_n, k.dv_full))


@numba.njit(cache=True)
def _piece(v_lo, v_hi, c):
    """Peak, t1, t2, t3 and distance of one speed-up, by :func:`_distance`'s expressions."""
    a, n, jerk, n_jerk, two_jerk, one_plus_n, dv_full = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    dv = v_hi - v_lo
    if dv >= dv_full:
        peak = a
    else:
        q = two_jerk * dv * n / one_plus_n
        peak = math.sqrt(q) if q > 0.0 else 0.0
    if not dv > 0.0:
        return peak, 0.0, 0.0, 0.0, 0.0
    t1 = peak / jerk
    t2 = (dv - dv_full) / a if dv >= dv_full else 0.0
    t3 = peak / n_jerk
    v1 = v_lo + 0.5 * peak * t1
    v2 = v1 + peak * t2
    dist = (
        v_lo * t1 + peak * t1 * t1 / 6.0 + v1 * t2 + 0.5 * peak * t2 * t2
        + v2 * t3 + peak * t3 * t3 / 3.0
    )  # fmt: skip
    return peak, t1, t2, t3, dist


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _pieces_of(v_lo, v_hi, c):
    m = v_lo.size
    peak, t1, t2, t3, dist = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for i in range(m):
        peak[i], t1[i], t2[i], t3[i], dist[i] = _piece(v_lo[i], v_hi[i], c)
    return peak, t1, t2, t3, dist


@numba.njit(cache=True)
def _needed(before, after, p, c):
    return _piece(min(before, p), p, c)[4] + _piece(min(after, p), p, c)[4]


@numba.njit(cache=True)
def _root_bracket(b, f, d, lo, hi, c):
    """Speeds ``p1 < p2`` around the plateau whose transitions need ``d``: every plateau up to
    ``p1`` needs at most ``d`` and every one from ``p2`` on more, each by a margin far above
    the rounding of :func:`_needed` (checked there; the need never falls with the plateau).
    ``(-inf, inf)`` when that cannot be shown (then the bisection evaluates every step)."""
    a, z = lo, hi
    fa, fz = _needed(b, f, a, c) - d, _needed(b, f, z, c) - d
    if not (fa < 0.0 < fz):
        return -np.inf, np.inf
    side = 0
    x = a
    for _ in range(20):  # Illinois regula falsi
        x = (a * fz - z * fa) / (fz - fa)
        if not a < x < z:
            x = 0.5 * (a + z)
        fx = _needed(b, f, x, c) - d
        if fx > 0.0:
            z, fz = x, fx
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = x, fx
            if side == -1:
                fz *= 0.5
            side = -1
        if z - a < 1e-8:
            break
    delta = 1e-7
    eps = 1e-9 * d + 1e-9
    p1, p2 = x - delta, x + delta
    if _needed(b, f, p1, c) <= d - eps and _needed(b, f, p2, c) > d + eps:
        return p1, p2
    return -np.inf, np.inf


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _plateaus(before, after, length, cap, c, snap_mps):
    m = before.size
    out = np.empty(m)
    for i in range(m):
        b, f, d, top = before[i], after[i], length[i], cap[i]
        lo = min(min(b, f), top)
        hi = top
        if _needed(b, f, hi, c) <= d:
            lo = hi
        elif d > 0.0:
            # Bisection to 1e-9 m/s. Its comparisons far from the root are known from an
            # estimate of it (regula falsi), once the distance needed is checked to be below
            # d a little under the estimate and above it a little over (it never falls with
            # the plateau): the same comparisons, so the same plateau, with ~half the
            # evaluations; without such a bracket every comparison is evaluated.
            p1, p2 = _root_bracket(b, f, d, lo, hi, c)
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if mid <= p1:
                    fits = True
                elif mid >= p2:
                    fits = False
                else:
                    fits = _needed(b, f, mid, c) <= d
                if fits:
                    lo = mid
                else:
                    hi = mid
                if not hi - lo > 1e-9:
                    break
        for nb in (b, f):
            if abs(nb - lo) < snap_mps and nb <= top and _needed(b, f, nb, c) <= d:
                lo = nb
        out[i] = lo
    return out


def max_plateaus_mps(before_mps, after_mps, length_m, cap_mps, driver: DriverModel) -> np.ndarray:
    """:func:`max_plateau_mps` over arrays, by bisection to 1e-9 m/s on each element (not
    the scalar closed forms: the router's weights of a whole region at once), with the
    same snapping to a neighbour's speed."""
    given = (before_mps, after_mps, length_m, cap_mps)
    arrays = np.broadcast_arrays(*(np.asarray(q, dtype=np.float64) for q in given))
    flat = [np.ascontiguousarray(q).ravel() for q in arrays]
    out = _plateaus(*flat, _constants(_kinematics(driver)), SNAP_MPS)
    return out.reshape(arrays[0].shape)


def _distances(k: _Kinematics, v_lo: np.ndarray, v_hi: np.ndarray) -> np.ndarray:
    """:func:`_distance` over arrays, by the same expressions (the same floats)."""
    return _transition_arrays(k, v_lo, v_hi)[4]


def transition_pieces(
    v_lo_mps, v_hi_mps, driver: DriverModel
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Peak acceleration (m/s²), R1/R2/R3 durations (s) and distance (m) of every
    speed-up ``v_lo → v_hi`` over arrays (0 where ``v_hi <= v_lo``); a slow-down is
    its time mirror between the same speeds. The vectorized :func:`accel_pieces`."""
    v_lo = np.asarray(v_lo_mps, dtype=np.float64)
    v_hi = np.asarray(v_hi_mps, dtype=np.float64)
    return _transition_arrays(_kinematics(driver), v_lo, v_hi)


def transition_distances_m(v_lo_mps, v_hi_mps, driver: DriverModel) -> np.ndarray:
    """The vectorized :func:`transition_distance_m` (the same floats)."""
    return transition_pieces(v_lo_mps, v_hi_mps, driver)[4]


def launch_samples(
    v_lo_mps, v_hi_mps, driver: DriverModel, n_samples: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``n_samples`` mid-step samples of every speed-up ``v_lo → v_hi`` (R1–R3).

    Returns
    -------
    dt_s, x_m, v_mps, a_mps2
        Step, distance from the start, speed and acceleration, shape ``(N, n_samples)``.
    duration_s, distance_m
        Per speed-up, shape ``(N,)``.

    A slow-down is the time mirror: ``v``, ``−a`` and ``distance − x`` reversed.
    """
    v_lo = np.ascontiguousarray(v_lo_mps, dtype=np.float64)
    peak, t1, t2, t3, dist = transition_pieces(v_lo, v_hi_mps, driver)
    total = t1 + t2 + t3
    x, v, a = _launch_samples(v_lo, peak, t1, t2, t3, total, int(n_samples))
    dt = np.broadcast_to((total / n_samples)[:, None], x.shape)
    return dt, x, v, a, total, dist


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _launch_samples(v_lo, peak, t1, t2, t3, total, n_s):
    """:func:`launch_samples`' mid-step samples, sample by sample (compiled: ~40 array
    passes in numpy). Jerk J = peak/t1 in R1 and taper n·J = peak/t3 in R3 (0 where
    the piece has no duration: the trapezoid's R1 and R3)."""
    rows = v_lo.size
    x_o = np.empty((rows, n_s))
    v_o = np.empty((rows, n_s))
    a_o = np.empty((rows, n_s))
    for r in range(rows):
        v0, pk, d1, d2 = v_lo[r], peak[r], t1[r], t2[r]
        jerk = pk / d1 if d1 > 0 else 0.0
        taper = pk / t3[r] if t3[r] > 0 else 0.0
        v1 = v0 + 0.5 * pk * d1
        x1 = v0 * d1 + pk * d1 * d1 / 6.0
        v2 = v1 + pk * d2
        x2 = x1 + v1 * d2 + 0.5 * pk * d2 * d2
        for s in range(n_s):
            tau = total[r] * ((s + 0.5) / n_s)
            s2 = tau - d1
            s3 = s2 - d2
            if tau < d1:
                v_o[r, s] = v0 + 0.5 * jerk * (tau * tau)
                a_o[r, s] = jerk * tau
                x_o[r, s] = v0 * tau + jerk * (tau * tau * tau) / 6.0
            elif s3 < 0:
                v_o[r, s] = v1 + pk * s2
                a_o[r, s] = pk
                x_o[r, s] = x1 + v1 * s2 + 0.5 * pk * (s2 * s2)
            else:
                v_o[r, s] = v2 + pk * s3 - 0.5 * taper * (s3 * s3)
                a_o[r, s] = pk - taper * s3
                x_o[r, s] = x2 + v2 * s3 + 0.5 * pk * (s3 * s3) - taper * (s3 * s3 * s3) / 6.0
    return x_o, v_o, a_o


def _one_transition_speed(k: _Kinematics, v_lo: float, length_m: float) -> float:
    """The speed ``v_hi`` with ``_distance(k, v_lo, v_hi) == length_m`` (closed form)."""
    b0 = v_lo * (k.t1 + k.t3) + k.b0_const
    if length_m >= b0:
        # Full regime: a·t2²/2 + b1·t2 − (L − b0) = 0, the positive root in its
        # cancellation-free form.
        b1 = v_lo + k.b1_const
        rest = length_m - b0
        t2 = 2.0 * rest / (b1 + math.sqrt(b1 * b1 + 2.0 * k.a * rest))
        return v_lo + k.dv_full + k.a * t2
    # Reduced regime: the one real root of peak³ + p·peak + q = 0 (p ≥ 0 > q) by
    # Cardano, peak = u + w with u·w = −p/3, written as −q / (u² − u·w + w²) so that
    # no two terms cancel.
    p = k.cubic_p * v_lo
    q = -k.cubic_q * length_m
    u = math.cbrt(-0.5 * q + math.sqrt(0.25 * q * q + p * p * p / 27.0))
    if u == 0.0:  # a length that underflows q: no speed gained
        return v_lo
    w = p / (3.0 * u)
    peak = -q / (u * u + p / 3.0 + w * w)
    return v_lo + peak * peak * k.one_plus_n / (k.two_jerk * k.n)


def _slope(k: _Kinematics, v_lo: float, dv: float) -> float:
    """d/dΔv of ``_distance(k, v_lo, v_lo + Δv)`` for Δv > 0."""
    if dv >= k.dv_full:
        return (v_lo + k.b1_const + (dv - k.dv_full)) / k.a
    root = math.sqrt(dv)
    return 0.5 * k.sigma1 * v_lo / root + 1.5 * k.sigma3 * root


def _two_transition_speed(
    k: _Kinematics, v_min: float, v_max: float, length_m: float, top: float
) -> float:
    """The plateau ``p`` in (v_max, top) whose two transitions, from ``v_min`` and from
    ``v_max``, add up to ``length_m``; ``top`` must need more than that (NaN if not found).

    Newton's method in ``s = √(p − v_max)``: the distance is then smooth, increasing
    and convex in ``s`` (the √Δv of the reduced regime becomes linear), so Newton
    from ``top`` approaches the root monotonically from above.
    """
    delta = v_max - v_min
    s = math.sqrt(top - v_max)
    for _ in range(60):
        u = s * s
        p = v_max + u
        miss = _distance(k, v_min, p) + _distance(k, v_max, p) - length_m
        if u >= k.dv_full:
            d_hi = 2.0 * s * _slope(k, v_max, u)
        else:
            d_hi = k.sigma1 * v_max + 3.0 * k.sigma3 * u
        d_ds = 2.0 * s * _slope(k, v_min, u + delta) + d_hi  # d(distance)/ds
        if miss <= 0.0:
            # Reached, or crossed by round-off at convergence: accepted when p is then
            # within Brent's tolerance of the root (−miss / (d/dp), d/dp = d/ds / 2s);
            # a real overshoot (not expected: convex) is left to the caller's fallback.
            return p if -miss * 2.0 * s <= (1e-10 + 1e-13 * p) * d_ds else math.nan
        step = miss / d_ds
        if not step > 0.0:
            return math.nan
        if 2.0 * s * step <= 1e-15 * p:  # converged to round-off (p may be a hair infeasible)
            return p
        s = max(s - step, 0.0)
    return math.nan


def _max_plateau(
    k: _Kinematics, v_before: float, v_after: float, length_m: float, cap: float
) -> float:
    """:func:`max_plateau_mps` on a driver's constants."""
    # Most calls of a plan end here: the limit fits (the same sum as needed(cap)).
    if _distance(k, v_before, cap) + _distance(k, v_after, cap) <= length_m:
        return cap
    lo = min(v_before, v_after, cap)
    if length_m <= 0.0:
        return lo

    def needed(p: float) -> float:
        return _distance(k, v_before, p) + _distance(k, v_after, p)

    # needed() is continuous and strictly increasing on [lo, cap]. Up to the higher
    # neighbour (or with both neighbours at one speed) only one transition costs
    # distance, and beyond both neighbours' full-acceleration speeds both are
    # quadratic in the plateau: closed forms. The rest (the higher neighbour's
    # transition at reduced acceleration) is Newton's method; Brent's method is
    # the fallback. The result is then moved to the feasible side, so the plateau
    # always fits.
    v_min, v_max = min(v_before, v_after), max(v_before, v_after)
    root = math.nan
    if v_max >= cap or needed(v_max) >= length_m:
        root = _one_transition_speed(k, v_min, length_m)
    elif v_min == v_max:
        root = _one_transition_speed(k, v_min, 0.5 * length_m)
    elif needed(v_max + k.dv_full) <= length_m:
        # Both full: with u = t2 of the higher neighbour's transition and δ the time the
        # lower one's R2 runs longer, a·u² + bq·u + c = 0 (c = needed(v_max + dv_full) − L).
        delta = (v_max - v_min) / k.a
        bq = v_min + k.b1_const + k.a * delta + v_max + k.b1_const
        c = needed(v_max + k.dv_full) - length_m
        u = -2.0 * c / (bq + math.sqrt(bq * bq - 4.0 * k.a * c))
        root = v_max + k.dv_full + k.a * u
    else:
        root = _two_transition_speed(k, v_min, v_max, length_m, min(cap, v_max + k.dv_full))
    if lo <= root <= cap:
        lo = root
    else:
        lo = float(brentq(lambda p: needed(p) - length_m, lo, cap, xtol=1e-10, rtol=1e-13))
    while needed(lo) > length_m:
        lo = max(lo - 1e-10 - 1e-13 * lo, min(v_before, v_after, cap))
    # A transition distance grows like sqrt(Δv) for small Δv (the peak
    # acceleration is lowered with it), so a plateau a hair above a neighbour
    # costs a disproportionate distance and makes neighbours lower each other
    # in ever smaller steps. Snapping to the neighbour's speed is
    # feasible when needed() allows it, and costs under SNAP_MPS of speed.
    close = [
        v
        for v in (v_before, v_after)
        if abs(v - lo) < SNAP_MPS and v <= cap and needed(v) <= length_m
    ]
    return max(close) if close else lo


def accel_pieces(dv_mps: float, driver: DriverModel) -> list[Piece]:
    """Regions R1–R3 that raise the speed by ``dv_mps`` from rest acceleration to rest acceleration.

    When the speed change is too small for the peak acceleration to develop,
    R2 vanishes and the peak is lowered, keeping J and n, to
    ``a' = sqrt(2·J·Δv·n/(1+n))`` (docs/model.md §1).
    """
    if dv_mps <= 0.0:
        return []
    a = driver.max_accel_mps2
    n = driver.taper_ratio
    jerk = driver.peak_jerk_mps3
    dv_full = driver.full_accel_speed_change_mps
    if dv_mps >= dv_full:
        peak = a
        t2 = (dv_mps - dv_full) / a
    else:
        peak = math.sqrt(2.0 * jerk * dv_mps * n / (1.0 + n))
        t2 = 0.0
    if math.isinf(jerk):
        # Trapezoid: the acceleration jumps; only the constant-acceleration region remains.
        return [(dv_mps / a, a, 0.0)]
    t1 = peak / jerk
    t3 = peak / (n * jerk)
    return [(t1, 0.0, jerk), (t2, peak, 0.0), (t3, peak, -n * jerk)]


def decel_pieces(dv_mps: float, driver: DriverModel) -> list[Piece]:
    """Regions R5–R7 that lower the speed by ``dv_mps``: the time mirror of :func:`accel_pieces`.

    Mirroring ``v_dec(t) = v_acc(T − t)`` reverses the order, negates the
    acceleration and keeps the jerk: a piece ``(τ, a0, j)`` becomes
    ``(τ, −(a0 + j·τ), j)``.
    """
    return [(tau, -(a0 + j * tau), j) for tau, a0, j in reversed(accel_pieces(dv_mps, driver))]


def pieces_distance_m(v_start_mps: float, pieces: list[Piece]) -> tuple[float, float, float]:
    """Integrate pieces from ``v_start_mps``: returns (distance m, end speed m/s, duration s)."""
    x = 0.0
    v = v_start_mps
    t = 0.0
    for tau, a0, j in pieces:
        x += v * tau + 0.5 * a0 * tau * tau + j * tau**3 / 6.0
        v += a0 * tau + 0.5 * j * tau * tau
        t += tau
    return x, v, t


def transition_distance_m(v_lo_mps: float, v_hi_mps: float, driver: DriverModel) -> float:
    """Distance to change speed between ``v_lo`` and ``v_hi`` (the same either way, by symmetry)."""
    return _distance(_kinematics(driver), v_lo_mps, v_hi_mps)


def transition_duration_s(v_lo_mps: float, v_hi_mps: float, driver: DriverModel) -> float:
    """Time to change speed between ``v_lo`` and ``v_hi``."""
    if v_hi_mps <= v_lo_mps:
        return 0.0
    return sum(p[0] for p in accel_pieces(v_hi_mps - v_lo_mps, driver))


def critical_distance_m(
    cruise_speed_mps: float,
    driver: DriverModel,
    *,
    v_start_mps: float = 0.0,
    v_end_mps: float = 0.0,
) -> float:
    """Shortest distance in which a mode ``v_start → cruise → v_end`` reaches its cruise speed.

    0 → 90 km/h → 0 at 1.5 m/s² gives 578.3 m (docs/model.md §1; thesis 0.58 km).
    """
    return transition_distance_m(v_start_mps, cruise_speed_mps, driver) + transition_distance_m(
        v_end_mps, cruise_speed_mps, driver
    )


def max_plateau_mps(
    v_before_mps: float,
    v_after_mps: float,
    length_m: float,
    v_cap_mps: float,
    driver: DriverModel,
) -> float:
    """Highest speed ≤ ``v_cap_mps`` a stretch of ``length_m`` can hold between two speeds.

    The stretch is entered at ``min(v_before, plateau)`` and left at
    ``min(v_after, plateau)``: the vehicle accelerates inside the stretch when
    it comes in slower, and brakes inside it when it must leave slower. The
    answer is never below ``min(v_before, v_after, v_cap)``, which needs no
    distance at all.
    """
    return _max_plateau(_kinematics(driver), v_before_mps, v_after_mps, length_m, v_cap_mps)

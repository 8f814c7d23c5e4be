"""Vehicle-feasible synthesis: the driver's wish capped by what the vehicle can deliver.

The Calibrated Hill Model describes what the driver *wants*: a speed at every place of
the route. On a climb, or at speed, a real vehicle may not have the force for it. The
vehicle's limits enter as :class:`TractionLimits`: the largest tractive force at the
wheels at each speed (motor torque and power, battery discharge power and drivetrain
losses, tabulated by ``app.energy.traction.traction_limits`` from the full powertrain
model) and the glider's road load. :func:`cap_trajectory` then drives the wish as a
vehicle would, in the distance domain:

* wherever the wish needs no more force than the vehicle has, it is followed exactly;
* where it needs more, the vehicle accelerates with all it has (``a = (F_max(v) −
  road load) / m_i``, at most the driver's peak acceleration), falling behind the
  wish; on a climb it cannot hold at the wished speed it slows to what its power
  sustains; it rejoins the wish where the two speeds meet again (at the latest when
  the wish brakes for the next stop);
* braking is never limited: what regeneration cannot take, the friction brakes do;
* a grade steeper than the vehicle can hold or start on (its force at standstill) is
  not drivable: that stop-to-stop part is left as the wish and reported as a *stall*.

The capped stretches become pieces of constant acceleration (steps of at most
``step_s``, each ending on the grade breaks it meets), so the result is again a
piecewise-jerk :class:`~app.synthesis.trajectory.Trajectory` and is sampled, thinned
and sectioned exactly like an uncapped one. A trajectory the vehicle can follow comes
back unchanged, piece for piece.

The loops are compiled with numba: the capped integration is sequential by nature
(each step starts where the last ended), and it runs on the router's hot path.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from app.synthesis._jit import numba
from app.synthesis.trajectory import Trajectory

G_MPS2 = 9.80665  # as app.energy.vehicle.G_MPS2, for the compiled kernels
STEP_S = 0.1
"""Longest constant-acceleration step of a capped stretch, s (the profiles' sample step)."""
CHECK_S = 0.05
"""Spacing of the feasibility checks inside a jerk piece, s (grade breaks are checked too)."""
STALL_MPS = 0.05
"""A capped vehicle slower than this that cannot accelerate has stalled."""
FORCE_MARGIN = 0.995
"""Share of the tabulated force the cap allows: the energy model checks each sampled step
at its mean speed, and interpolation between table speeds may overstate a convex limit."""
GRADE_TABLE_STEP = 0.0005
GRADE_TABLE_MAX = 1.0
_MAX_PIECES = 2_000_000
_AT_BREAK_M = 1e-9
_REST_MPS = 1e-6


@dataclass(frozen=True)
class TractionLimits:
    """What a vehicle can deliver at the wheels, and its road load (SI units).

    Parameters
    ----------
    speed_step_mps
        Step of the speed grid of ``max_force_n`` (the grid starts at 0).
    max_force_n
        Largest tractive force at the wheels at each grid speed, N, already multiplied
        by :data:`FORCE_MARGIN`; beyond the grid the last power (force × speed) holds.
    mass_kg, inertial_mass_kg
        Vehicle mass and inertial mass (rotating parts included).
    c0_n, c1_n_per_mps, c2_n_per_mps2
        Road load ``c0 + c1·v`` (times cos β) ``+ c2·v²``, as the glider model's.
    name
        What the limits belong to (a vehicle name), for messages.
    """

    speed_step_mps: float
    max_force_n: np.ndarray
    mass_kg: float
    inertial_mass_kg: float
    c0_n: float
    c1_n_per_mps: float
    c2_n_per_mps2: float
    name: str = ""

    @functools.cached_property
    def force_never_rises(self) -> bool:
        """Whether ``max_force_n`` never rises with speed (then a stretch's least force is
        the one at its highest speed, which :func:`_never_short`'s bound uses)."""
        return bool(np.all(np.diff(self.max_force_n) <= 0.0))

    def params(self) -> np.ndarray:
        """The scalars the kernels read, in their order."""
        return np.array((self.speed_step_mps, self.mass_kg, self.inertial_mass_kg, self.c0_n,
                         self.c1_n_per_mps, self.c2_n_per_mps2), dtype=np.float64)  # fmt: skip

    def force_n(self, v_mps) -> np.ndarray:
        """Largest tractive force (N) at speeds ``v_mps`` (broadcasting)."""
        v = np.asarray(v_mps, dtype=np.float64)
        f = self.max_force_n
        v_top = (f.size - 1) * self.speed_step_mps
        grid = np.interp(v, np.arange(f.size) * self.speed_step_mps, f)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(v > v_top, f[-1] * v_top / np.maximum(v, 1e-300), grid)

    def road_force_n(self, v_mps, grade) -> np.ndarray:
        """Road load plus grade force (N) at constant speed, broadcasting: the glider
        model's (:func:`app.energy.tractive.road_load_n`, on these coefficients), by the
        kernels' own scalar ``_road``, so synthesis needs nothing of the energy package
        (docs/architecture.md)."""
        v, g = np.broadcast_arrays(np.asarray(v_mps, dtype=np.float64),
                                   np.asarray(grade, dtype=np.float64))  # fmt: skip
        return _road_many(np.ascontiguousarray(v).ravel(), np.ascontiguousarray(g).ravel(),
                          self.params()).reshape(v.shape)  # fmt: skip

    def max_accel_mps2(self, v_mps, grade) -> np.ndarray:
        """Largest acceleration (m/s²) the vehicle can reach at ``v_mps`` on ``grade``."""
        return (self.force_n(v_mps) - self.road_force_n(v_mps, grade)) / self.inertial_mass_kg

    def top_speed_mps(self, grade) -> np.ndarray:
        """Highest constant speed (m/s) the vehicle can hold on ``grade`` (0 where it cannot
        even hold still), for arrays. The surplus force ``F_max(v) − road load`` only falls
        with speed, so this is a bisection; it is tabulated over grades once (every
        :data:`GRADE_TABLE_STEP`) and interpolated."""
        table = self._top_speed_table()
        g = np.asarray(grade, dtype=np.float64)
        return np.interp(g, table[0], table[1])

    def sustainable_speed_mps(self, grade, cap_mps) -> np.ndarray:
        """Highest constant speed (m/s), at most ``cap_mps``, the vehicle can hold on
        ``grade`` (broadcasting): below its top speed there, the surplus is positive."""
        return np.minimum(np.asarray(cap_mps, dtype=np.float64), self.top_speed_mps(grade))

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the compiled twins of :meth:`force_n` and :meth:`top_speed_mps` read: the
        force table's speeds and forces, the top-speed table's grades and speeds."""
        f = np.ascontiguousarray(self.max_force_n, dtype=np.float64)
        table = self._top_speed_table()
        return (np.arange(f.size) * self.speed_step_mps, f,
                np.ascontiguousarray(table[0]), np.ascontiguousarray(table[1]))  # fmt: skip

    def _top_speed_table(self) -> np.ndarray:
        cached = self.__dict__.get("_table")
        if cached is not None:
            return cached
        g = np.arange(-GRADE_TABLE_MAX, GRADE_TABLE_MAX + GRADE_TABLE_STEP / 2, GRADE_TABLE_STEP)
        v_top = (self.max_force_n.size - 1) * self.speed_step_mps
        lo, hi = np.zeros(g.size), np.full(g.size, 4.0 * v_top)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            fits = self.max_accel_mps2(mid, g) >= 0.0
            lo = np.where(fits, mid, lo)
            hi = np.where(fits, hi, mid)
        holds = self.max_accel_mps2(np.zeros(g.size), g) >= 0.0
        table = np.array((g, np.where(holds, lo, 0.0)))
        object.__setattr__(self, "_table", table)  # a cache on a frozen dataclass
        return table


@dataclass(frozen=True)
class CapReport:
    """How the vehicle's limits changed a trajectory.

    ``limited_s`` is the time driven at the vehicle's limit (capped pieces), ``delay_s``
    the time the trajectory gained; ``stall_x_m`` / ``stall_grade`` where a part could
    not be driven (left as the wish), empty when every part could.
    """

    limited_s: float
    delay_s: float
    stall_x_m: np.ndarray
    stall_grade: np.ndarray
    limited_t0_s: np.ndarray
    limited_t1_s: np.ndarray

    @property
    def feasible(self) -> bool:
        return self.stall_x_m.size == 0


def cap_trajectory(
    traj: Trajectory,
    grade_breaks_m: np.ndarray,
    grade_values: np.ndarray,
    limits: TractionLimits,
    max_accel_mps2: float,
    *,
    step_s: float = STEP_S,
) -> tuple[Trajectory, CapReport, np.ndarray]:
    """The trajectory the vehicle drives when the driver wishes ``traj`` (module docstring).

    Parameters
    ----------
    traj
        The wish, starting at distance 0.
    grade_breaks_m, grade_values
        The road's grade, piecewise constant from each break (m from the start).
    limits
        The vehicle's :class:`TractionLimits`.
    max_accel_mps2
        The driver's peak acceleration: the most a vehicle behind its wish accelerates.

    Returns
    -------
    trajectory, report, piece_end_s
        The capped trajectory, its :class:`CapReport`, and the time at which each of
        ``traj``'s pieces ends in it (the stops and dwells are where they were, later).
    """
    p = traj.arrays()
    breaks = np.ascontiguousarray(grade_breaks_m, dtype=np.float64)
    values = np.ascontiguousarray(grade_values, dtype=np.float64)
    if breaks.size == 0:
        breaks, values = np.zeros(1), np.zeros(1)
    par = _kernel_params(limits, max_accel_mps2, step_s)
    out = _cap(p["dur"], p["a0"], p["j"], p["v0"], p["x0"], breaks, values,
               np.ascontiguousarray(limits.max_force_n, dtype=np.float64), par)  # fmt: skip
    dur, a0, j, limited, done, stall_x, stall_g = out
    end_s = np.cumsum(dur)
    piece_end_s = np.where(done > 0, end_s[np.maximum(done - 1, 0)], 0.0)
    start_s = end_s - dur
    capped = Trajectory(traj.v_start_mps)
    capped.extend_arrays(dur, a0, j)
    report = CapReport(
        limited_s=float(dur[limited].sum()),
        delay_s=float(end_s[-1] - p["dur"].sum()) if dur.size else 0.0,
        stall_x_m=stall_x,
        stall_grade=stall_g,
        limited_t0_s=start_s[limited],
        limited_t1_s=end_s[limited],
    )
    return capped, report, piece_end_s


def _kernel_params(limits: TractionLimits, max_accel_mps2: float, step_s: float) -> np.ndarray:
    """The kernels' scalars: the limits', the driver's peak, the step, the check interval,
    and whether the force table never rises with speed (for :func:`_never_short`)."""
    monotone = float(limits.force_never_rises)
    return np.append(limits.params(), (max_accel_mps2, step_s, CHECK_S, monotone))


# ---------------------------------------------------------------------- compiled twins
# Of TractionLimits' numpy methods, by their arithmetic (the same floats), for loops over
# samples (the router's transition weights); ``tables()`` gives their arrays. Each takes a
# row of points: a compiled call that passes arrays costs more than one interpolation.
@numba.njit(cache=True)
def interp_into(x, xp, fp, out):
    """``out[:] = np.interp(x, xp, fp)``, by numpy's arithmetic."""
    n = xp.size
    span = xp[n - 1] - xp[0]
    for i in range(x.size):
        xi = x[i]
        if xi < xp[0]:
            out[i] = fp[0]
            continue
        # The last j with xp[j] <= xi (np.interp's binary search finds the same): guessed
        # as on an even grid (the tables are), then stepped to it.
        j = int((xi - xp[0]) / span * (n - 1)) if span > 0 and xi < xp[n - 1] else n - 1
        j = min(max(j, 0), n - 1)
        while j + 1 < n and xp[j + 1] <= xi:
            j += 1
        while j > 0 and xp[j] > xi:
            j -= 1
        if j >= n - 1:
            out[i] = fp[n - 1]
            continue
        if xp[j] == xi:
            out[i] = fp[j]
            continue
        slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
        res = slope * (xi - xp[j]) + fp[j]
        if math.isnan(res):
            res = slope * (xi - xp[j + 1]) + fp[j + 1]
            if math.isnan(res) and fp[j] == fp[j + 1]:
                res = fp[j]
        out[i] = res


@numba.njit(cache=True)
def max_forces_n(v, speeds, forces, out):
    """:meth:`TractionLimits.force_n` of the speeds ``v``, into ``out``."""
    interp_into(v, speeds, forces, out)
    v_top = speeds[speeds.size - 1]
    for i in range(v.size):
        if v[i] > v_top:
            out[i] = forces[forces.size - 1] * v_top / max(v[i], 1e-300)


@numba.njit(cache=True)
def top_speeds_mps(grade, top_grades, top_speeds, out):
    """:meth:`TractionLimits.top_speed_mps` of the grades ``grade``, into ``out`` (the
    sustainable speed is the least of it and the wished one)."""
    interp_into(grade, top_grades, top_speeds, out)


# ---------------------------------------------------------------------- compiled kernels
# Written with scalar loops (a binary search, element copies) where numpy slicing would
# do: numba compiles those a few times faster, and a fresh checkout compiles them once.
@numba.njit(cache=True)
def _force(v, dv, tab):
    k = v / dv
    n = tab.size
    if k >= n - 1:
        return tab[n - 1] * ((n - 1) * dv) / v
    i = int(k)
    w = k - i
    return tab[i] * (1.0 - w) + tab[i + 1] * w


@numba.njit(cache=True)
def _road(v, g, par):
    """:func:`app.energy.tractive.road_load_n` for one speed and grade (compiled twin)."""
    cos_b = 1.0 / math.sqrt(1.0 + g * g)
    f = par[4] * v * cos_b + par[5] * v * v + par[1] * G_MPS2 * g * cos_b
    if v > 0.0:
        f += par[3] * cos_b
    return f


@numba.njit(cache=True)
def _road_many(v, g, par):
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = _road(v[i], g[i], par)
    return out


@numba.njit(cache=True)
def _surplus(v, a, g, tab, par):
    """Force the vehicle has left (N) when the wish is speed v, acceleration a on grade g;
    none is needed coming to rest or standing (the brakes hold a stopped car)."""
    if v < _REST_MPS and a <= 0.0:
        return 0.0
    return _force(v, par[0], tab) - _road(v, g, par) - par[2] * a


@numba.njit(cache=True)
def _grade_index(x, breaks):
    """The grade piece at x going forward: a position within _AT_BREAK_M of a break is past
    it (the closed forms land on a break only to rounding)."""
    x = x + _AT_BREAK_M
    lo, hi = 0, breaks.size
    while lo < hi:
        mid = (lo + hi) // 2
        if breaks[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return max(lo - 1, 0)


@numba.njit(cache=True)
def _piece_x(x0, v0, a0, j, tau):
    return x0 + tau * (v0 + tau * (0.5 * a0 + tau * j / 6.0))


@numba.njit(cache=True)
def _piece_tau(x0, v0, a0, j, dur, x):
    """Time into a piece at which it reaches distance x (distance is monotone in a piece)."""
    gap = x - x0
    if gap <= 0.0:
        return 0.0
    x1 = _piece_x(x0, v0, a0, j, dur)
    if x >= x1:
        return dur
    lo, hi = 0.0, dur
    tau = dur * gap / max(x1 - x0, 1e-300)
    for _ in range(60):
        f = _piece_x(x0, v0, a0, j, tau) - x
        if f > 0.0:
            hi = tau
        else:
            lo = tau
        v = v0 + tau * (a0 + 0.5 * j * tau)
        if abs(f) < 1e-12:
            break
        nt = tau - f / v if v > 1e-9 else 0.5 * (lo + hi)
        tau = nt if lo < nt < hi else 0.5 * (lo + hi)
    return tau


@numba.njit(cache=True)
def _first_shortfall(i, ts, dur, a0, jk, v0, x0, breaks, values, tab, par):
    """First time in [ts, dur[i]] at which wish piece i needs more force than there is
    (the last feasible time before it, refined by bisection), or -1 if none."""
    d = dur[i]
    if v0[i] == 0.0 and a0[i] == 0.0 and jk[i] == 0.0:
        return -1.0  # standing: nothing to deliver
    xs = _piece_x(x0[i], v0[i], a0[i], jk[i], ts)
    xe = _piece_x(x0[i], v0[i], a0[i], jk[i], d)
    b = _grade_index(xs, breaks)
    steady = a0[i] == 0.0 and jk[i] == 0.0
    if steady:
        v = v0[i]
        if _surplus(v, 0.0, values[b], tab, par) < 0.0:
            return ts
        b += 1
        while b < breaks.size and breaks[b] < xe:
            if _surplus(v, 0.0, values[b], tab, par) < 0.0:
                return max((breaks[b] - x0[i]) / v, ts)
            b += 1
        return -1.0
    if par[9] > 0.0 and _never_short(i, ts, xe, b, dur, a0, jk, v0, breaks, values, tab, par):
        return -1.0
    hc = par[8]
    t_prev = ts
    n = int(math.ceil((d - ts) / hc))  # noqa: RUF046 (numba's ceil of a float is a float)
    for m in range(n + 1):
        t = min(ts + m * hc, d)
        x = _piece_x(x0[i], v0[i], a0[i], jk[i], t)
        # Grade breaks passed since the last check: the force need jumps there.
        while b + 1 < breaks.size and breaks[b + 1] <= x + _AT_BREAK_M:
            b += 1
            tb = _piece_tau(x0[i], v0[i], a0[i], jk[i], d, breaks[b])
            vb = v0[i] + tb * (a0[i] + 0.5 * jk[i] * tb)
            if _surplus(vb, a0[i] + jk[i] * tb, values[b], tab, par) < 0.0:
                if tb <= t_prev:
                    return t_prev
                return _refine(i, t_prev, tb, a0, jk, v0, x0, breaks, values, tab, par)
        v = v0[i] + t * (a0[i] + 0.5 * jk[i] * t)
        if _surplus(v, a0[i] + jk[i] * t, values[b], tab, par) < 0.0:
            if m == 0:
                return ts
            return _refine(i, t_prev, t, a0, jk, v0, x0, breaks, values, tab, par)
        t_prev = t
    return -1.0


@numba.njit(cache=True)
def _never_short(i, ts, xe, b, dur, a0, jk, v0, breaks, values, tab, par):
    """Whether wish piece i, from ts on, is within the limit by a bound: its highest
    acceleration, speed and grade against the force at its highest speed (the table
    never rises with speed) and the larger road load at either speed end (convex in
    speed). Most pieces are far from the limit; for them the scan at every check
    interval is skipped, and where the bound fails the scan decides as before."""
    d = dur[i]
    a_hi = max(a0[i] + jk[i] * ts, a0[i] + jk[i] * d)
    v_s = v0[i] + ts * (a0[i] + 0.5 * jk[i] * ts)
    v_e = v0[i] + d * (a0[i] + 0.5 * jk[i] * d)
    v_lo, v_hi = min(v_s, v_e), max(v_s, v_e)
    if jk[i] != 0.0:
        tc = -a0[i] / jk[i]  # where the acceleration crosses zero: a speed extremum
        if ts < tc < d:
            vc = v0[i] + tc * (a0[i] + 0.5 * jk[i] * tc)
            v_lo, v_hi = min(v_lo, vc), max(v_hi, vc)
    g_hi = values[b]
    k = b + 1
    while k < breaks.size and breaks[k] <= xe + _AT_BREAK_M:
        g_hi = max(g_hi, values[k])
        k += 1
    road_hi = max(_road(max(v_lo, 1e-9), g_hi, par), _road(v_hi, g_hi, par))
    return _force(v_hi, par[0], tab) - road_hi - par[2] * a_hi >= 0.0


@numba.njit(cache=True)
def _refine(i, t_ok, t_bad, a0, jk, v0, x0, breaks, values, tab, par):
    for _ in range(40):
        mid = 0.5 * (t_ok + t_bad)
        x = _piece_x(x0[i], v0[i], a0[i], jk[i], mid)
        g = values[_grade_index(x, breaks)]
        v = v0[i] + mid * (a0[i] + 0.5 * jk[i] * mid)
        if _surplus(v, a0[i] + jk[i] * mid, g, tab, par) < 0.0:
            t_bad = mid
        else:
            t_ok = mid
        if t_bad - t_ok < 1e-9:
            break
    return t_ok


@numba.njit(cache=True)
def _accel(u, g, tab, par):
    """Largest acceleration at speed u on grade g, at most the driver's peak."""
    return min((_force(u, par[0], tab) - _road(u, g, par)) / par[2], par[6])


@numba.njit(cache=True)
def _cap(dur, a0, jk, v0, x0, breaks, values, tab, par):
    n_in = dur.size
    buf = np.empty((4, 2 * n_in + 64))  # rows: duration, start acceleration, jerk, limited
    done = np.zeros(n_in, dtype=np.int64)
    stall_x = np.empty(n_in + 1)
    stall_g = np.empty(n_in + 1)
    n_stall = 0
    n = 0
    h = par[7]
    x_end = 0.0
    if n_in > 0:
        x_end = _piece_x(x0[n_in - 1], v0[n_in - 1], a0[n_in - 1], jk[n_in - 1], dur[n_in - 1])
    i = np.int64(0)
    ts = 0.0
    part_in = 0  # first input piece of the current stop-to-stop part, and its first output
    part_out = 0
    moved = False
    budget = 4 * n_in + 1_000_000  # a guard: every pass makes progress along the wish
    while i < n_in:
        budget -= 1
        if budget < 0:
            break
        if ts == 0.0 and v0[i] == 0.0 and moved:
            part_in, part_out, moved = i, n, False
        if v0[i] > 0.0 or a0[i] != 0.0 or jk[i] != 0.0:
            moved = True
        t_b = _first_shortfall(i, ts, dur, a0, jk, v0, x0, breaks, values, tab, par)
        if t_b < 0.0:
            t_b = dur[i]
        if t_b > ts:  # the feasible part of the wish piece
            if n + 2 >= buf.shape[1]:
                buf = _grow(buf, n)
            buf[0, n] = t_b - ts
            buf[1, n] = a0[i] + jk[i] * ts
            buf[2, n] = jk[i]
            buf[3, n] = 0.0
            n += 1
        if t_b >= dur[i]:
            done[i] = n
            i += 1
            ts = 0.0
            continue
        # The vehicle falls behind the wish at t_b: drive at its limit until they meet.
        x = _piece_x(x0[i], v0[i], a0[i], jk[i], t_b)
        u = v0[i] + t_b * (a0[i] + 0.5 * jk[i] * t_b)
        p = i
        stalled = False
        while True:
            b = _grade_index(x, breaks)
            g = values[b]
            x_next_break = breaks[b + 1] if b + 1 < breaks.size else np.inf
            # The acceleration the vehicle has at the step's highest speed: a_max falls
            # with speed, so the step is within the limit at every instant, and so is any
            # part of it an energy model samples (a mean-speed value is not, at the
            # step's fast end, where a sample step ending on a grade break may fall).
            a_est = _accel(u, g, tab, par)
            u_est = max(u + a_est * h, 0.0)
            a = _accel(max(u, u_est), g, tab, par)
            if a <= 0.0 and u + a * h <= STALL_MPS:
                # Slowing to a halt on this grade: it cannot be climbed.
                stalled = True
                break
            tau = h
            dx = u * tau + 0.5 * a * tau * tau
            if x + dx > x_next_break:
                gap = x_next_break - x
                disc = u * u + 2.0 * a * gap
                tau = 2.0 * gap / (u + math.sqrt(max(disc, 0.0)))
                dx = gap
            if x + dx >= x_end:
                dx = x_end - x
                tau = 2.0 * dx / max(u + math.sqrt(max(u * u + 2.0 * a * dx, 0.0)), 1e-300)
            x1 = x + dx
            u1 = u + a * tau
            # The wish at x1: its piece, time into it and speed.
            while p < n_in - 1 and _piece_x(x0[p], v0[p], a0[p], jk[p], dur[p]) <= x1:
                p += 1
            tw = _piece_tau(x0[p], v0[p], a0[p], jk[p], dur[p], x1)
            vw = v0[p] + tw * (a0[p] + 0.5 * jk[p] * tw)
            if n + 2 >= buf.shape[1]:
                buf = _grow(buf, n)
            if x1 >= x_end and u1 < vw:
                # The trajectory ends before the vehicle is back on the wish (only where
                # the wish does not end at rest: the router's transition tables).
                if tau <= 0.0:
                    tau = 1e-12
                buf[0, n] = tau
                buf[1, n] = a
                buf[2, n] = 0.0
                buf[3, n] = 1.0
                n += 1
                for q in range(i, n_in):
                    done[q] = n
                i = n_in
                break
            if u1 >= vw:
                # Met: the step ends on the wish (a constant acceleration over dx).
                if dx > 0.0:
                    tau = 2.0 * dx / max(u + vw, 1e-300)
                    buf[0, n] = tau
                    buf[1, n] = (vw - u) / tau
                    buf[2, n] = 0.0
                    buf[3, n] = 1.0
                    n += 1
                for q in range(i, p):
                    done[q] = n
                i, ts = p, tw
                if ts >= dur[i]:
                    done[i] = n
                    i += 1
                    ts = 0.0
                break
            if tau > 0.0:
                buf[0, n] = tau
                buf[1, n] = a
                buf[2, n] = 0.0
                buf[3, n] = 1.0
                n += 1
            x, u = x1, u1
            if n > _MAX_PIECES:  # a guard, never met: give the part up as the wish
                stalled = True
                break
        if stalled:
            stall_x[n_stall] = x
            stall_g[n_stall] = values[_grade_index(x, breaks)]
            n_stall += 1
            # The part cannot be driven: keep it as the wish, to its next rest.
            n = part_out
            q = part_in
            seen_motion = False
            while q < n_in:
                at_rest = v0[q] == 0.0 and a0[q] == 0.0 and jk[q] == 0.0
                if seen_motion and v0[q] == 0.0 and (at_rest or q > part_in):
                    break
                if not at_rest:
                    seen_motion = True
                if n + 2 >= buf.shape[1]:
                    buf = _grow(buf, n)
                buf[0, n] = dur[q]
                buf[1, n] = a0[q]
                buf[2, n] = jk[q]
                buf[3, n] = 0.0
                n += 1
                done[q] = n
                q += 1
            i, ts = q, 0.0
            part_in, part_out, moved = q, n, False
    o_dur, o_a0, o_j = np.empty(n), np.empty(n), np.empty(n)
    o_lim = np.empty(n, dtype=np.bool_)
    for k in range(n):
        o_dur[k], o_a0[k], o_j[k], o_lim[k] = buf[0, k], buf[1, k], buf[2, k], buf[3, k] > 0.5
    s_x, s_g = np.empty(n_stall), np.empty(n_stall)
    for k in range(n_stall):
        s_x[k], s_g[k] = stall_x[k], stall_g[k]
    return o_dur, o_a0, o_j, o_lim, done, s_x, s_g


@numba.njit(cache=True)
def _grow(buf, n):
    new = np.empty((4, 2 * buf.shape[1]))
    for r in range(4):
        for k in range(n):
            new[r, k] = buf[r, k]
    return new


def cap_launches(
    v_lo: np.ndarray,
    v_hi: np.ndarray,
    peak_mps2: np.ndarray,
    t1_s: np.ndarray,
    t2_s: np.ndarray,
    t3_s: np.ndarray,
    grade_step_m: np.ndarray,
    grades: np.ndarray,
    limits: TractionLimits,
    max_accel_mps2: float,
    taper_jerk_mps3: float,
    n_samples: int,
    *,
    step_s: float = STEP_S,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Launches ``v_lo → v_hi`` (R1–R3 of the given peak acceleration and durations, then
    on at ``v_hi``) capped by the vehicle (:func:`cap_trajectory`), sampled for the
    router's transition weights.

    Row ``r``'s grade is ``grades[r, k]`` from ``k·grade_step_m[r]`` on (the last to the
    end). Each launch ends where the vehicle reaches ``v_hi`` (on the wish again), or at
    the end of its grade grid if it never does (a speed it cannot reach there).

    Returns
    -------
    dt_s, x_m, v_mps, a_mps2, duration_s, distance_m
        ``n_samples`` mid-step samples per row (shape ``(R, n_samples)``) of the capped
        launch, and its duration and distance per row.
    """
    par = _kernel_params(limits, max_accel_mps2, step_s)
    return _cap_launches(
        np.ascontiguousarray(v_lo, dtype=np.float64), np.ascontiguousarray(v_hi, dtype=np.float64),
        np.ascontiguousarray(peak_mps2, dtype=np.float64),
        np.ascontiguousarray(t1_s, dtype=np.float64), np.ascontiguousarray(t2_s, dtype=np.float64),
        np.ascontiguousarray(t3_s, dtype=np.float64),
        np.ascontiguousarray(grade_step_m, dtype=np.float64),
        np.ascontiguousarray(grades, dtype=np.float64),
        np.ascontiguousarray(limits.max_force_n, dtype=np.float64), par, float(taper_jerk_mps3),
        int(n_samples),
    )  # fmt: skip


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _cap_launches(v_lo, v_hi, peak, t1, t2, t3, step_m, grades, tab, par, taper, n_s):
    rows = v_lo.size
    n_g = grades.shape[1]
    dt_o = np.zeros((rows, n_s))
    x_o = np.zeros((rows, n_s))
    v_o = np.zeros((rows, n_s))
    a_o = np.zeros((rows, n_s))
    dur_o = np.zeros(rows)
    dist_o = np.zeros(rows)
    dur = np.empty(4)
    a0 = np.empty(4)
    jk = np.empty(4)
    v0 = np.empty(4)
    x0 = np.empty(4)
    breaks = np.empty(n_g)
    for r in range(rows):
        jerk = peak[r] / t1[r] if t1[r] > 0.0 else 0.0
        taper_r = peak[r] / t3[r] if t3[r] > 0.0 else taper
        extent = step_m[r] * n_g
        dur[0], a0[0], jk[0] = t1[r], 0.0, jerk
        dur[1], a0[1], jk[1] = t2[r], peak[r], 0.0
        dur[2], a0[2], jk[2] = t3[r], peak[r], -taper_r
        dur[3], a0[3], jk[3] = extent / max(v_hi[r], 1e-3) + 1.0, 0.0, 0.0
        # Pieces of no duration are dropped (the trajectory's convention).
        m = 0
        v, x = v_lo[r], 0.0
        for q in range(4):
            if dur[q] > 0.0:
                dur[m], a0[m], jk[m], v0[m], x0[m] = dur[q], a0[q], jk[q], v, x
                x = _piece_x(x, v, a0[q], jk[q], dur[q])
                v = v + dur[q] * (a0[q] + 0.5 * jk[q] * dur[q])
                m += 1
        for k in range(n_g):
            breaks[k] = k * step_m[r]
        o_dur, o_a0, o_j, o_lim, _, _, _ = _cap(
            dur[:m], a0[:m], jk[:m], v0[:m], x0[:m], breaks, grades[r], tab, par
        )
        n_out = o_dur.size
        # The launch ends where the vehicle is at v_hi for good: before a final steady piece.
        last = n_out
        if last > 0 and o_a0[last - 1] == 0.0 and o_j[last - 1] == 0.0 and not o_lim[last - 1]:
            last -= 1
        total = 0.0
        for q in range(last):
            total += o_dur[q]
        dur_o[r] = total
        if total <= 0.0:
            continue
        h = total / n_s
        # Walk the output pieces once, sampling at mid-steps.
        q, t_q, x_q, v_q = 0, 0.0, 0.0, v_lo[r]
        for s in range(n_s):
            t = (s + 0.5) * h
            while q < last - 1 and t > t_q + o_dur[q]:
                d = o_dur[q]
                x_q = _piece_x(x_q, v_q, o_a0[q], o_j[q], d)
                v_q = v_q + d * (o_a0[q] + 0.5 * o_j[q] * d)
                t_q += d
                q += 1
            tau = min(t - t_q, o_dur[q])
            dt_o[r, s] = h
            x_o[r, s] = _piece_x(x_q, v_q, o_a0[q], o_j[q], tau)
            v_o[r, s] = v_q + tau * (o_a0[q] + 0.5 * o_j[q] * tau)
            a_o[r, s] = o_a0[q] + o_j[q] * tau
        d_tot = 0.0
        vq = v_lo[r]
        for q2 in range(last):
            d_tot = _piece_x(d_tot, vq, o_a0[q2], o_j[q2], o_dur[q2])
            vq = vq + o_dur[q2] * (o_a0[q2] + 0.5 * o_j[q2] * o_dur[q2])
        dist_o[r] = d_tot
    return dt_o, x_o, v_o, a_o, dur_o, dist_o


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels with a tiny case, so that the first
    request a server answers does not pay for it."""
    limits = TractionLimits(0.5, np.full(3, 1000.0), 1000.0, 1000.0, 100.0, 0.0, 0.3)
    traj = Trajectory()
    traj.extend([(2.0, 0.0, 1.0), (2.0, 2.0, -1.0)])
    cap_trajectory(traj, np.zeros(1), np.full(1, 0.1), limits, 2.0)
    one = np.ones(1)
    cap_launches(0 * one, 5 * one, one, one, one, one, one, np.zeros((1, 2)), limits, 2.0, 0.5, 4)

"""Piecewise-constant-jerk trajectories and their exact sampling.

A trajectory is a list of pieces ``(duration, start acceleration, jerk)``
whose start distance and speed are carried over analytically. Samples are the
closed-form polynomials evaluated on a uniform time grid, so the region
boundaries, the total time and the total distance are exact whatever the
step: nothing is integrated numerically.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from app.profile import FloatArray, SpeedProfile
from app.synthesis.hill import Piece

MAX_SAMPLES = 5_000_000
END_TOL_M = 1e-9
"""Distances this close to the end of a piece are reached at that end (see Trajectory.times_at)."""


REST_MPS = 1e-9
"""A piece's start speed below this is rest (rounding of the pieces' speed changes)."""


class ProfileTooLongError(ValueError):
    """Sampling would produce more samples than allowed (a memory guard)."""


class Trajectory:
    """An analytic piecewise-jerk trajectory starting at distance 0 and speed ``v_start_mps``."""

    def __init__(self, v_start_mps: float = 0.0) -> None:
        self._dur: list[float] = []
        self._a0: list[float] = []
        self._j: list[float] = []
        self.v_start_mps = v_start_mps

    def extend(self, pieces: Iterable[Piece]) -> None:
        for tau, a0, j in pieces:
            if tau > 0.0:
                self._dur.append(tau)
                self._a0.append(a0)
                self._j.append(j)

    def extend_arrays(self, dur: FloatArray, a0: FloatArray, j: FloatArray) -> None:
        """:meth:`extend` with the pieces as three arrays (pieces of no duration are skipped)."""
        keep = dur > 0.0
        self._dur.extend(dur[keep].tolist())
        self._a0.extend(a0[keep].tolist())
        self._j.extend(j[keep].tolist())

    def hold(self, duration_s: float) -> None:
        """Stand (or roll on at constant speed) for ``duration_s``."""
        self.extend([(duration_s, 0.0, 0.0)])

    def arrays(self) -> dict[str, FloatArray]:
        """Per-piece arrays: start time, duration, start and end distance, speed, accel, jerk."""
        dur = np.asarray(self._dur, dtype=np.float64)
        a0 = np.asarray(self._a0, dtype=np.float64)
        j = np.asarray(self._j, dtype=np.float64)
        dv = a0 * dur + 0.5 * j * dur**2
        v0 = self.v_start_mps + np.concatenate(([0.0], np.cumsum(dv)[:-1]))
        # A piece that starts at rest starts at exactly 0: the running sum leaves ~1e-15
        # m/s after a full stop, and a dwell "moving" at that speed would be charged the
        # motor's spinning losses while it stands (and its holding torque on a grade).
        # (Here, not only on the samples below: the dwell must also not creep, or its
        # samples' grade at a break on the stop line would depend on the rounding.)
        v0[np.abs(v0) < REST_MPS] = 0.0
        dx = v0 * dur + 0.5 * a0 * dur**2 + j * dur**3 / 6.0
        x1 = np.cumsum(dx)
        x0 = np.concatenate(([0.0], x1[:-1]))
        t0 = np.concatenate(([0.0], np.cumsum(dur)[:-1]))
        return {"t0": t0, "dur": dur, "x0": x0, "x1": x1, "v0": v0, "a0": a0, "j": j}

    @property
    def duration_s(self) -> float:
        return float(np.sum(self._dur))

    def times_at(self, x_m: FloatArray) -> FloatArray:
        """Times (s) at which the trajectory reaches the distances ``x_m`` (first passage).

        Distance is non-decreasing in time: closed form on pieces of constant
        acceleration (cruise, R2), Newton on the others, bisection where Newton
        has not converged (vectorized). A distance within :data:`END_TOL_M` (plus
        1e-13 relative) of a piece's end is reached at that end: a grade break at
        a stop is where the vehicle creeps its last nanometres at ~1e-7 m/s, and
        the time of the exact distance there is arbitrary (a rounding-level
        change of a length moves it by 1e-4 s, or past the dwell).
        """
        return self._times_at(self.arrays(), x_m)

    @staticmethod
    def _times_at(p: dict[str, FloatArray], x_m: FloatArray) -> FloatArray:
        x_end = p["x1"]
        xs = np.asarray(x_m, dtype=np.float64)
        tol = END_TOL_M + 1e-13 * np.abs(xs)
        idx = np.minimum(np.searchsorted(x_end, xs - tol, side="left"), x_end.size - 1)
        # Each break's piece, all coefficients in one gather.
        piece = np.array((p["x0"], p["v0"], p["a0"], p["j"], p["dur"], x_end, p["t0"]))[:, idx]
        x0, v0, a0, j, dur, x1, t0 = piece
        at_end = x1 <= xs + tol
        gap = xs - x0
        # Constant acceleration (most breaks fall on cruise pieces): the stable root of
        # x0 + v0·τ + a0·τ²/2 = x, which is gap / v0 on a cruise.
        quad = (j == 0.0) & (v0 > 0.0) & ~at_end
        with np.errstate(divide="ignore", invalid="ignore"):
            root = np.sqrt(np.maximum(v0 * v0 + 2.0 * a0 * gap, 0.0))
            tau = np.where(quad, 2.0 * gap / (v0 + root), dur)
        rest = np.flatnonzero(~(quad | at_end))
        if rest.size:
            x0r, v0r, a0r, jr, dr, x1r, _ = piece[:, rest]
            xr = xs[rest]
            c0, a2, j2, j6 = x0r - xr, 0.5 * a0r, 0.5 * jr, jr / 6.0

            def miss(tt):  # x(τ) − x, by Horner
                return c0 + tt * (v0r + tt * (a2 + tt * j6))

            # Newton from the linear guess (distance is monotone and smooth in a piece)
            # until the steps are below 1e-12 s, then bisection for any that did not
            # converge (a start from rest, v ≈ 0).
            tt = dr * (-c0 / np.maximum(x1r - x0r, 1e-300))
            for _ in range(6):
                v = v0r + tt * (a0r + tt * j2)
                new = np.minimum(np.maximum(tt - miss(tt) / np.maximum(v, 1e-9), 0.0), dr)
                converged = np.abs(new - tt).max() < 1e-12
                tt = new
                if converged:
                    break
            bad = np.abs(miss(tt)) > 1e-9
            if bad.any():
                lo, hi = np.zeros(int(bad.sum())), dr[bad].copy()
                sub = (c0[bad], v0r[bad], a2[bad], j6[bad])
                for _ in range(45):
                    mid = 0.5 * (lo + hi)
                    below = sub[0] + mid * (sub[1] + mid * (sub[2] + mid * sub[3])) < 0.0
                    lo = np.where(below, mid, lo)
                    hi = np.where(below, hi, mid)
                tt[bad] = hi
            tau[rest] = tt
        return t0 + np.minimum(np.maximum(tau, 0.0), dur)

    def sample(
        self,
        dt_s: float,
        *,
        max_samples: int = MAX_SAMPLES,
        extra_x_m: FloatArray | None = None,
        restart_t_s: FloatArray | None = None,
        restart_x_m: FloatArray | None = None,
        thin_steady_pieces: bool = False,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Evaluate on ``t = 0, dt, 2·dt, …`` plus the exact end time.

        ``extra_x_m`` adds a sample where the trajectory reaches each of these
        distances (the grade breaks, for the router: see :meth:`to_profile`), so
        the grid is then uniform but for those points. ``restart_t_s`` (increasing
        times after 0) restarts the uniform grid at each of them: every part between
        two restarts is sampled at ``T, T + dt, …`` and at its own end, as if it were
        sampled on its own (the router evaluates stop-to-stop sections apart, and
        caches them); ``restart_x_m``, the distances at those times, are then part ends
        too, where no extra sample is added (as at the trajectory's own ends). Raises
        :class:`ProfileTooLongError` past ``max_samples`` samples.

        ``thin_steady_pieces`` keeps, of the grid points on a *steady* piece (constant
        speed: a cruise or a dwell, 2/3 of a routed profile's samples), only the first
        and the last: the steps in between all have one speed, zero acceleration and
        (between the extra points, which stay) one grade, so any step-wise energy sum
        over the thinned samples equals the one over the full grid (to rounding), and
        every step that meets another piece is unchanged. :func:`refill_grid` puts the
        dropped grid points back.

        Returns
        -------
        t_s, x_m, v_mps, a_mps2
        """
        p = self.arrays()
        if p["dur"].size == 0:
            z = np.zeros(1)
            return z, z.copy(), np.full(1, self.v_start_mps), z.copy()
        total = float(p["t0"][-1] + p["dur"][-1])
        n_steps = int(np.floor(total / dt_s + 1e-9))
        if n_steps + 2 > max_samples:
            msg = (
                f"the profile lasts {total:.0f} s: {n_steps + 1} samples at dt {dt_s} s "
                f"exceed the limit of {max_samples}"
            )
            raise ProfileTooLongError(msg)
        steady = (p["a0"] == 0.0) & (p["j"] == 0.0)
        if thin_steady_pieces and total > 1.0:
            # The grid's points inside steady pieces are never made (a long batch is
            # mostly cruise: 10^8 points at 0.1 s); the thinning below then gives what
            # thinning the whole grid gives.
            restarts = np.zeros(0) if restart_t_s is None else restart_t_s
            starts, counts = _grid_parts(np.asarray(restarts, dtype=np.float64), total, dt_s)
            t = _grid_less_steady(starts, counts, total, dt_s, p["t0"], steady)
        elif restart_t_s is None or len(restart_t_s) == 0:
            t = np.arange(n_steps + 1, dtype=np.float64) * dt_s
            # The last grid point may fall a hair before the end; the end is always a sample.
            if total - t[-1] > 1e-9 * max(1.0, total):
                t = np.append(t, total)
            else:
                t[-1] = total
        else:
            t = _restarting_grid(np.asarray(restart_t_s, dtype=np.float64), total, dt_s)
        if thin_steady_pieces and t.size > 2:
            piece = np.repeat(
                np.arange(p["t0"].size), _run_lengths(np.searchsorted(t, p["t0"]), t.size)
            )
            mid = piece[1:-1]
            inner = (mid == piece[:-2]) & (mid == piece[2:]) & steady[mid]
            t = t[np.concatenate(([True], ~inner, [True]))]
        if extra_x_m is not None and len(extra_x_m):
            x_total = float(p["x1"][-1])
            xs = np.asarray(extra_x_m, dtype=np.float64)
            xs = xs[(xs > 1e-9) & (xs < x_total - 1e-9)]
            if restart_x_m is not None and len(restart_x_m):
                xs = xs[_away_from(xs, np.asarray(restart_x_m, dtype=np.float64), 1e-9)]
            t = _merge_unique(t, np.sort(self._times_at(p, xs)), grid_step=dt_s)
        # The piece under each sample, searchsorted(t0, t, "right") - 1 inverted: t is
        # sorted, so each piece covers the run of samples from the first one at or
        # after its start (a search of the ~100 piece starts, not of the ~10⁴ samples).
        # The pieces' polynomial coefficients are repeated over their samples in one go.
        counts = _run_lengths(np.searchsorted(t, p["t0"], side="left"), t.size)
        a0, j = p["a0"], p["j"]
        coef = np.array((p["t0"], p["dur"], p["x0"], p["v0"], a0, j, 0.5 * a0, 0.5 * j, j / 6.0))
        t0, dur, x0, v0, a0, j, a2, j2, j6 = np.repeat(coef, counts, axis=1)
        tau = np.minimum(t - t0, dur)
        x = x0 + tau * (v0 + tau * (a2 + tau * j6))
        v = v0 + tau * (a0 + tau * j2)
        a = a0 + tau * j
        # Round-off at the end of a braking region can leave -1e-15 m/s, and a sample at
        # a launch's start a hair inside it 1e-26 m/s: rest is rest (the powertrain charges
        # a spinning motor's losses at any speed above 0).
        v[v < REST_MPS] = 0.0
        return t, x, v, a

    def to_profile(
        self,
        dt_s: float,
        *,
        grade_breaks_m: FloatArray | None = None,
        grade_values: FloatArray | None = None,
        meta: dict | None = None,
        sample_grade_breaks: bool = False,
        restart_t_s: FloatArray | None = None,
        restart_x_m: FloatArray | None = None,
        thin_steady_pieces: bool = False,
    ) -> SpeedProfile:
        """Sample into a :class:`SpeedProfile`; grade is piecewise constant in distance.

        ``restart_t_s`` restarts the sample grid at those times, reached at distances
        ``restart_x_m``; ``thin_steady_pieces`` samples cruises and dwells at their ends
        only (:meth:`sample`).

        ``sample_grade_breaks`` adds a sample at every grade break, so that no step
        straddles a change of grade: the predictive model picks its coefficient by the
        sign of each step's power, and a step across a change from climbing to
        descending would get one coefficient for both (±1.5 % on an Andorra route at
        0.1 s; the router ranks candidates that differ by less).

        ``grade_breaks_m[i]`` is where ``grade_values[i]`` starts (the first break is 0).
        """
        extra = grade_breaks_m if sample_grade_breaks else None
        t, x, v, a = self.sample(
            dt_s, extra_x_m=extra, restart_t_s=restart_t_s, restart_x_m=restart_x_m,
            thin_steady_pieces=thin_steady_pieces,
        )  # fmt: skip
        if grade_breaks_m is None or grade_values is None or len(grade_values) == 0:
            g = np.zeros_like(t)
            h = np.zeros_like(t)
        else:
            breaks = np.asarray(grade_breaks_m, dtype=np.float64)
            values = np.asarray(grade_values, dtype=np.float64)
            rise = values / np.sqrt(1.0 + values * values)
            h_break = np.concatenate(([0.0], np.cumsum(rise[:-1] * np.diff(breaks))))
            if (
                breaks.size == values.size
                and (breaks[1:] >= breaks[:-1]).all()
                and (x[1:] >= x[:-1]).all()
            ):
                # The grade piece under each sample, as for the pieces in sample(): the
                # ~10² breaks searched among the sorted samples rather than the reverse.
                counts = _run_lengths(np.searchsorted(x, breaks, side="left"), x.size)
                g, h_at, rise_at, start_at = np.repeat(
                    np.array((values, h_break, rise, breaks)), counts, axis=1
                )
            else:
                gi = np.clip(np.searchsorted(breaks, x, side="right") - 1, 0, len(values) - 1)
                g, h_at, rise_at, start_at = values[gi], h_break[gi], rise[gi], breaks[gi]
            # Height along the road: rise = sin(atan(grade)) per metre travelled, exact
            # at every sample however the step falls across the grade pieces.
            h = h_at + rise_at * (x - start_at)
        return SpeedProfile(
            t_s=t, x_m=x, v_mps=v, a_mps2=a, grade=g, meta=dict(meta or {}), elevation_m=h
        )


def refill_grid(
    t_s: FloatArray,
    x_m: FloatArray,
    v_mps: FloatArray,
    a_mps2: FloatArray,
    grade: FloatArray,
    elevation_m: FloatArray,
    dt_s: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The samples of one part of a ``thin_steady_pieces`` profile (:meth:`Trajectory.sample`)
    with the dropped grid points ``t[0] + k·dt`` put back.

    Every dropped point lies inside a steady piece, between two kept samples ``p`` and
    ``q`` with one speed, zero acceleration and (no grade break between them: breaks
    are kept) one grade, so the point is ``x_p + v_p·(t − t_p)`` at ``v_p``, ``a = 0``,
    the grade of that climb, with the height interpolated: what sampling the full grid
    gives, to rounding. Hand-written because it inverts our own thinning (no library has it).
    """
    n = int(np.floor((t_s[-1] - t_s[0]) / dt_s + 1e-9))
    grid = t_s[0] + np.arange(n + 1, dtype=np.float64) * dt_s
    pos = np.searchsorted(t_s, grid)
    nxt = np.abs(t_s[np.minimum(pos, t_s.size - 1)] - grid)
    prv = np.abs(grid - t_s[np.maximum(pos - 1, 0)])
    missing = grid[np.minimum(nxt, prv) > 1e-9 * max(1.0, float(t_s[-1]))]
    if missing.size == 0:
        return t_s, x_m, v_mps, a_mps2, grade, elevation_m
    p = np.searchsorted(t_s, missing) - 1
    q = p + 1
    tau = missing - t_s[p]
    frac = tau / (t_s[q] - t_s[p])
    # The grade between p and q: from the climb when moving (a kept sample at a grade
    # break may carry either side's value, to rounding of its distance), else p's.
    dx, dh = x_m[q] - x_m[p], elevation_m[q] - elevation_m[p]
    moving = dx > 1e-6
    rise = np.clip(np.divide(dh, dx, out=np.zeros_like(dx), where=moving), -0.99, 0.99)
    g = np.where(moving, rise / np.sqrt(1.0 - rise * rise), grade[p])
    new = (missing, x_m[p] + v_mps[p] * tau, v_mps[p], np.zeros(missing.size), g,
           elevation_m[p] + dh * frac)  # fmt: skip
    at = q + np.arange(missing.size)  # where each new sample lands in the merged arrays
    out = []
    for old_arr, new_arr in zip((t_s, x_m, v_mps, a_mps2, grade, elevation_m), new, strict=True):
        merged = np.empty(old_arr.size + missing.size)
        keep = np.ones(merged.size, dtype=bool)
        keep[at] = False
        merged[at] = new_arr
        merged[keep] = old_arr
        out.append(merged)
    return tuple(out)  # type: ignore[return-value]


def _away_from(xs: FloatArray, points: FloatArray, tol: float) -> FloatArray:
    """Per ``xs``: is it farther than ``tol`` from every one of ``points``."""
    pts = np.sort(points)
    i = np.searchsorted(pts, xs)
    below = np.abs(xs - pts[np.maximum(i - 1, 0)])
    above = np.abs(pts[np.minimum(i, pts.size - 1)] - xs)
    return np.minimum(below, above) > tol


def _restarting_grid(restart_t_s: FloatArray, total_s: float, dt_s: float) -> FloatArray:
    """``0, dt, …`` restarted at each of ``restart_t_s``; every part's end is a sample.

    Within a part of duration ``D`` the offsets are ``0, dt, …, n·dt`` with
    ``n = floor(D/dt)`` (the last dropped if within 1e-9 of ``D``: :meth:`Trajectory.sample`
    on the part alone snaps it to the end), and the part's end is the next part's start.
    """
    starts, n = _grid_parts(restart_t_s, total_s, dt_s)
    first = np.concatenate(([0], np.cumsum(n)[:-1]))
    offset = (np.arange(int(n.sum())) - np.repeat(first, n)) * dt_s
    return np.append(np.repeat(starts, n) + offset, total_s)


def _grid_parts(
    restart_t_s: FloatArray, total_s: float, dt_s: float
) -> tuple[FloatArray, np.ndarray]:
    """The parts of :func:`_restarting_grid`: each one's start and its number of grid
    points (``start + k·dt`` for ``k < n``; the end ``total_s`` comes after them all)."""
    inner = restart_t_s[(restart_t_s > 1e-9) & (restart_t_s < total_s - 1e-9)]
    starts = np.concatenate(([0.0], inner[np.diff(inner, prepend=0.0) > 1e-9]))
    ends = np.append(starts[1:], total_s)
    dur = ends - starts
    n = np.floor(dur / dt_s + 1e-9).astype(np.int64) + 1  # offsets 0 … floor(D/dt)
    # An offset within 1e-9 of the part's end is the end (the next part's start) itself.
    n -= (dur - (n - 1) * dt_s) <= 1e-9 * np.maximum(1.0, dur)
    return starts, np.maximum(n, 1)


def _grid_less_steady(
    starts: FloatArray,
    n: np.ndarray,
    total_s: float,
    dt_s: float,
    t0: FloatArray,
    steady: np.ndarray,
) -> FloatArray:
    """The grid of parts ``starts[q] + k·dt`` (``k < n[q]``) and ``total_s`` (the floats of
    :func:`_restarting_grid`), but of the points that fall in one steady piece (starting
    at ``t0``) only the first and the last: every point the thinning of
    :meth:`Trajectory.sample` keeps, and no point inside a steady run that it would drop.

    The time axis is cut at every part and piece start; in each interval, the grid points
    of its part form one range of ``k``, found by its bounds (hand-written: a grid by
    ranges, which numpy has no call for).
    """
    b = np.sort(np.concatenate((starts, t0)), kind="stable")
    b = b[np.concatenate((np.diff(b) > 0.0, [True]))]  # each cut once
    part = np.clip(np.searchsorted(starts, b, side="right") - 1, 0, starts.size - 1)
    piece = np.clip(np.searchsorted(t0, b, side="right") - 1, 0, t0.size - 1)
    s = starts[part]
    k_lo = _first_k(s, b, dt_s, n[part])
    k_hi = np.append(_first_k(s[:-1], b[1:], dt_s, n[part[:-1]]), n[part[-1]])
    k_hi = np.where(np.append(part[1:] != part[:-1], False), n[part], k_hi)
    count = np.maximum(k_hi - k_lo, 0)
    # Steady intervals keep their first and last points only.
    thin = steady[piece] & (count > 2)
    keep = np.where(thin, 2, count)
    ivl = np.repeat(np.arange(b.size), keep)
    rank = np.arange(ivl.size) - np.repeat(np.cumsum(keep) - keep, keep)
    k = k_lo[ivl] + np.where(thin[ivl] & (rank == 1), count[ivl] - 1, rank)
    return np.append(s[ivl] + k * dt_s, total_s)


def _first_k(s: FloatArray, x: FloatArray, dt_s: float, n: np.ndarray) -> np.ndarray:
    """Per entry: the first ``k`` in ``0 … n`` with ``s + k·dt >= x`` (``n`` if none), by the
    grid's own floats."""
    k = np.clip(np.ceil((x - s) / dt_s), 0, n).astype(np.int64)
    down = (k > 0) & (s + (k - 1) * dt_s >= x)
    k = k - down
    up = (k < n) & (s + k * dt_s < x)
    return k + up


def _run_lengths(starts: np.ndarray, n: int) -> np.ndarray:
    """Samples per interval, given where each interval's run of ``n`` sorted samples starts.

    ``np.repeat(np.arange(len(starts)), _run_lengths(starts, n))`` is then
    ``clip(searchsorted(edges, samples, "right") - 1, 0, len(starts) - 1)`` for
    ``starts = searchsorted(samples, edges, "left")`` (edges and samples sorted);
    samples before the first edge go to the first interval.
    """
    counts = np.empty_like(starts)
    counts[:-1] = starts[1:] - starts[:-1]
    counts[-1] = n - starts[-1]
    counts[0] += starts[0]
    return counts


def _merge_unique(grid: FloatArray, extra: FloatArray, *, grid_step: float) -> FloatArray:
    """Sorted union of a sorted uniform ``grid`` and sorted ``extra`` points, less near-duplicates.

    The same as ``t = np.sort(np.concatenate((grid, extra)))`` followed by dropping
    every ``t[i]`` within 1e-9 s of ``t[i - 1]``, with the work on the few extra
    points: grid points are ``grid_step`` apart, so only pairs with an extra
    point can be that close (the generic form is used for steps that are not).
    """
    if extra.size == 0:
        return grid
    pos = np.searchsorted(grid, extra, side="right") + np.arange(extra.size)
    out = np.empty(grid.size + extra.size)
    from_grid = np.ones(out.size, dtype=bool)
    from_grid[pos] = False
    out[pos] = extra
    out[from_grid] = grid
    if grid_step <= 1e-6:
        return out[np.concatenate(([True], np.diff(out) > 1e-9))]
    prev = pos[pos > 0]
    after = pos[pos < out.size - 1] + 1
    drop = np.concatenate(
        (prev[out[prev] - out[prev - 1] <= 1e-9], after[out[after] - out[after - 1] <= 1e-9])
    )
    return np.delete(out, drop) if drop.size else out

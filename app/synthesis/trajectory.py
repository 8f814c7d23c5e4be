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

        Distance is non-decreasing in time: closed form on cruise pieces, Newton on
        the others, bisection where Newton has not converged (vectorized).
        """
        return self._times_at(self.arrays(), x_m)

    @staticmethod
    def _times_at(p: dict[str, FloatArray], x_m: FloatArray) -> FloatArray:
        x_end = p["x1"]
        xs = np.asarray(x_m, dtype=np.float64)
        idx = np.clip(np.searchsorted(x_end, xs, side="left"), 0, p["dur"].size - 1)
        x0, v0, a0, j = p["x0"][idx], p["v0"][idx], p["a0"][idx], p["j"][idx]
        dur = p["dur"][idx]
        # Most breaks fall on cruise pieces: closed form there, bisection elsewhere.
        cruise = (a0 == 0.0) & (j == 0.0) & (v0 > 0.0)
        tau = np.where(cruise, (xs - x0) / np.where(cruise, v0, 1.0), 0.0)
        rest = np.flatnonzero(~cruise)
        if rest.size:
            x0r, v0r, a0r, jr, xr, dr = x0[rest], v0[rest], a0[rest], j[rest], xs[rest], dur[rest]

            def x_at(tt):
                return x0r + v0r * tt + 0.5 * a0r * tt**2 + jr * tt**3 / 6.0

            # Newton from the linear guess (distance is monotone and smooth in a piece),
            # then bisection for any that did not converge (a start from rest, v ≈ 0).
            span = np.maximum(x_end[idx][rest] - x0r, 1e-300)
            tt = np.clip(dr * (xr - x0r) / span, 0.0, dr)
            for _ in range(6):
                v = v0r + a0r * tt + 0.5 * jr * tt**2
                tt = np.clip(tt - (x_at(tt) - xr) / np.maximum(v, 1e-9), 0.0, dr)
            bad = np.abs(x_at(tt) - xr) > 1e-9
            if np.any(bad):
                lo, hi = np.zeros(int(bad.sum())), dr[bad].copy()
                sub = (x0r[bad], v0r[bad], a0r[bad], jr[bad], xr[bad])
                for _ in range(45):
                    mid = 0.5 * (lo + hi)
                    below = (
                        sub[0] + sub[1] * mid + 0.5 * sub[2] * mid**2 + sub[3] * mid**3 / 6 < sub[4]
                    )
                    lo = np.where(below, mid, lo)
                    hi = np.where(below, hi, mid)
                tt[bad] = hi
            tau[rest] = tt
        return p["t0"][idx] + np.clip(tau, 0.0, dur)

    def sample(
        self,
        dt_s: float,
        *,
        max_samples: int = MAX_SAMPLES,
        extra_x_m: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Evaluate on ``t = 0, dt, 2·dt, …`` plus the exact end time.

        ``extra_x_m`` adds a sample where the trajectory reaches each of these
        distances (the grade breaks, for the router: see :meth:`to_profile`), so
        the grid is then uniform but for those points. Raises
        :class:`ProfileTooLongError` past ``max_samples`` samples.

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
        t = np.arange(n_steps + 1, dtype=np.float64) * dt_s
        # The last grid point may fall a hair before the end; the end is always a sample.
        if total - t[-1] > 1e-9 * max(1.0, total):
            t = np.append(t, total)
        else:
            t[-1] = total
        if extra_x_m is not None and len(extra_x_m):
            x_total = float(p["x1"][-1])
            xs = np.asarray(extra_x_m, dtype=np.float64)
            xs = xs[(xs > 1e-9) & (xs < x_total - 1e-9)]
            t = np.sort(np.concatenate((t, self._times_at(p, xs))))
            t = t[np.concatenate(([True], np.diff(t) > 1e-9))]
        idx = np.clip(np.searchsorted(p["t0"], t, side="right") - 1, 0, p["dur"].size - 1)
        tau = np.minimum(t - p["t0"][idx], p["dur"][idx])
        a0, j, v0 = p["a0"][idx], p["j"][idx], p["v0"][idx]
        x = p["x0"][idx] + v0 * tau + 0.5 * a0 * tau**2 + j * tau**3 / 6.0
        v = v0 + a0 * tau + 0.5 * j * tau**2
        a = a0 + j * tau
        # Round-off at the end of a braking region can leave -1e-15 m/s.
        np.maximum(v, 0.0, out=v)
        return t, x, v, a

    def to_profile(
        self,
        dt_s: float,
        *,
        grade_breaks_m: FloatArray | None = None,
        grade_values: FloatArray | None = None,
        meta: dict | None = None,
        sample_grade_breaks: bool = False,
    ) -> SpeedProfile:
        """Sample into a :class:`SpeedProfile`; grade is piecewise constant in distance.

        ``sample_grade_breaks`` adds a sample at every grade break, so that no step
        straddles a change of grade: the predictive model picks its coefficient by the
        sign of each step's power, and a step across a change from climbing to
        descending would get one coefficient for both (±1.5 % on an Andorra route at
        0.1 s; the router ranks candidates that differ by less).

        ``grade_breaks_m[i]`` is where ``grade_values[i]`` starts (the first break is 0).
        """
        extra = grade_breaks_m if sample_grade_breaks else None
        t, x, v, a = self.sample(dt_s, extra_x_m=extra)
        if grade_breaks_m is None or grade_values is None or len(grade_values) == 0:
            g = np.zeros_like(t)
            h = np.zeros_like(t)
        else:
            breaks = np.asarray(grade_breaks_m, dtype=np.float64)
            values = np.asarray(grade_values, dtype=np.float64)
            gi = np.clip(np.searchsorted(breaks, x, side="right") - 1, 0, len(values) - 1)
            g = values[gi]
            # Height along the road: rise = sin(atan(grade)) per metre travelled, exact
            # at every sample however the step falls across the grade pieces.
            rise = values / np.sqrt(1.0 + values * values)
            h_break = np.concatenate(([0.0], np.cumsum(rise[:-1] * np.diff(breaks))))
            h = h_break[gi] + rise[gi] * (x - breaks[gi])
        return SpeedProfile(
            t_s=t, x_m=x, v_mps=v, a_mps2=a, grade=g, meta=dict(meta or {}), elevation_m=h
        )

"""The one data type for speed traces: :class:`SpeedProfile`.

A profile is what the synthesis engine produces and what every energy model
consumes. A measured drive cycle (UDDS, a GPS trace) becomes a profile through
:meth:`SpeedProfile.from_speed_trace`, so the energy models never know whether
a trace was synthesized or driven.

All arrays are SI: seconds, metres, m/s, m/s²; grade is rise over run
(dimensionless, 0.05 = 5 %).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SpeedProfile:
    """Sampled speed trace: time, distance, speed, acceleration and road grade.

    Parameters
    ----------
    t_s
        Sample times in s, strictly increasing, starting anywhere (usually 0).
    x_m
        Distance travelled in m at each sample, non-decreasing.
    v_mps
        Speed in m/s, non-negative.
    a_mps2
        Acceleration in m/s² at each sample (the analytic value for synthesized
        profiles, a finite-difference estimate for measured ones).
    grade
        Road grade (rise over run) under the vehicle at each sample.
    meta
        Free-form provenance (source cycle, plan summary); not compared.
    elevation_m
        Optional height above the start at each sample, m. Synthesized profiles
        carry it (integrated exactly from their piecewise grade), so energy models
        can take each step's climb from it instead of averaging the grade at the
        step's two ends: over a grade change that average is off by up to half a
        step of climb, a per-route error of ~1 % on Andorra's 25–50 m pieces.
    """

    t_s: FloatArray
    x_m: FloatArray
    v_mps: FloatArray
    a_mps2: FloatArray
    grade: FloatArray
    meta: dict = field(default_factory=dict, compare=False)
    elevation_m: FloatArray | None = None

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("t_s", "x_m", "v_mps", "a_mps2", "grade"):
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if arr.ndim != 1:
                msg = f"SpeedProfile.{name} must be one-dimensional, got shape {arr.shape}"
                raise ValueError(msg)
            arrays[name] = arr
            object.__setattr__(self, name, arr)
        n = arrays["t_s"].size
        for name, arr in arrays.items():
            if arr.size != n:
                msg = f"SpeedProfile.{name} has {arr.size} samples but t_s has {n}"
                raise ValueError(msg)
            if not np.all(np.isfinite(arr)):
                msg = f"SpeedProfile.{name} contains NaN or infinite values"
                raise ValueError(msg)
        if n < 1:
            msg = "SpeedProfile needs at least one sample"
            raise ValueError(msg)
        if self.elevation_m is not None:
            elev = np.ascontiguousarray(self.elevation_m, dtype=np.float64)
            if elev.shape != (n,) or not np.all(np.isfinite(elev)):
                msg = f"SpeedProfile.elevation_m must be {n} finite values"
                raise ValueError(msg)
            object.__setattr__(self, "elevation_m", elev)
        if n > 1 and np.any(np.diff(arrays["t_s"]) <= 0):
            msg = "SpeedProfile.t_s must be strictly increasing"
            raise ValueError(msg)
        if np.any(arrays["v_mps"] < 0):
            msg = "SpeedProfile.v_mps must be non-negative"
            raise ValueError(msg)

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_speed_trace(
        cls,
        t_s: ArrayLike,
        v_mps: ArrayLike,
        grade: ArrayLike | float | None = None,
        *,
        meta: dict | None = None,
    ) -> SpeedProfile:
        """Build a profile from a measured speed trace (a drive cycle, a GPS log).

        Distance is the trapezoidal integral of speed; acceleration is the
        backward difference ``(v[i] - v[i-1]) / (t[i] - t[i-1])``, the
        convention of backward-facing simulators such as FASTSim, so that the
        energy of a step uses the acceleration that produced its end speed. The
        first sample's acceleration is that of the first step.

        Parameters
        ----------
        t_s
            Times in s, strictly increasing.
        v_mps
            Speeds in m/s, non-negative.
        grade
            Grade per sample (rise over run), a scalar, or None for level road.
        """
        t = np.asarray(t_s, dtype=np.float64)
        v = np.asarray(v_mps, dtype=np.float64)
        if t.shape != v.shape:
            msg = f"t_s has {t.size} samples but v_mps has {v.size}"
            raise ValueError(msg)
        if t.size >= 2 and np.any(np.diff(t) <= 0):
            msg = "t_s must be strictly increasing"
            raise ValueError(msg)
        if grade is None:
            g = np.zeros_like(t)
        else:
            g = np.broadcast_to(np.asarray(grade, dtype=np.float64), t.shape).copy()
        if t.size >= 2:
            dt = np.diff(t)
            x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)))
            a_steps = np.diff(v) / dt
            a = np.concatenate((a_steps[:1], a_steps))
        else:
            x = np.zeros_like(t)
            a = np.zeros_like(t)
        return cls(t_s=t, x_m=x, v_mps=v, a_mps2=a, grade=g, meta=dict(meta or {}))

    # ------------------------------------------------------------------ summaries
    @property
    def n_samples(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def distance_m(self) -> float:
        return float(self.x_m[-1] - self.x_m[0])

    @property
    def peak_speed_mps(self) -> float:
        return float(self.v_mps.max())

    @property
    def isp_m2ps3(self) -> FloatArray:
        """Inertial specific power ``v·a`` in m²/s³ (thesis §1.5): power per unit mass."""
        return self.v_mps * self.a_mps2

    @property
    def rms_speed_mps(self) -> float:
        """Time-RMS speed ``sqrt(∫v² dt / T)`` in m/s (trapezoidal in time)."""
        if self.n_samples < 2:
            return float(self.v_mps[0])
        v2 = self.v_mps**2
        integral = np.sum(0.5 * (v2[1:] + v2[:-1]) * np.diff(self.t_s))
        return float(np.sqrt(integral / self.duration_s))

    @property
    def mean_speed_mps(self) -> float:
        return self.distance_m / self.duration_s if self.duration_s > 0 else 0.0

    @property
    def mean_positive_accel_mps2(self) -> float:
        """Time average of the acceleration over the samples where it is positive (m/s²)."""
        pos = self.a_mps2 > 1e-9
        return float(self.a_mps2[pos].mean()) if np.any(pos) else 0.0

    def summary(self) -> dict[str, float]:
        """Headline figures in SI units."""
        return {
            "duration_s": self.duration_s,
            "distance_m": self.distance_m,
            "peak_speed_mps": self.peak_speed_mps,
            "rms_speed_mps": self.rms_speed_mps,
            "mean_speed_mps": self.mean_speed_mps,
            "mean_positive_accel_mps2": self.mean_positive_accel_mps2,
            "peak_isp_m2ps3": float(self.isp_m2ps3.max()),
        }

    def window(self, t_start_s: float, t_end_s: float) -> SpeedProfile:
        """The samples with ``t_start_s <= t <= t_end_s``, distance re-zeroed."""
        sel = (self.t_s >= t_start_s) & (self.t_s <= t_end_s)
        if not np.any(sel):
            msg = f"no samples between {t_start_s} s and {t_end_s} s"
            raise ValueError(msg)
        elev = (
            None if self.elevation_m is None else self.elevation_m[sel] - self.elevation_m[sel][0]
        )
        return SpeedProfile(
            t_s=self.t_s[sel],
            x_m=self.x_m[sel] - self.x_m[sel][0],
            v_mps=self.v_mps[sel],
            a_mps2=self.a_mps2[sel],
            grade=self.grade[sel],
            meta=dict(self.meta),
            elevation_m=elev,
        )

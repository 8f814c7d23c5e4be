"""Tractive force and power at the wheels (glider model, docs/model.md §2, thesis Eq. 1-4/2-1).

Profiles are integrated step by step: over the step from sample ``i-1`` to ``i``
the speed is the step mean ``v̄ = (v[i-1] + v[i])/2``, the acceleration the
step's ``Δv/Δt`` and the grade the mean of the two samples. With that choice
the inertia energy of every step is exactly ``½·m_i·(v[i]² − v[i-1]²)`` and the
grade energy exactly ``m·g·Δh``, so kinetic and potential energy are conserved
to rounding on any trace (the convention of FASTSim and other backward-facing
simulators).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.energy.vehicle import G_MPS2, Glider
from app.profile import SpeedProfile
from app.synthesis._jit import numba

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Steps:
    """A profile as integration steps: duration, mean speed, acceleration, grade."""

    dt_s: FloatArray
    v_mps: FloatArray
    a_mps2: FloatArray
    grade: FloatArray

    @classmethod
    def from_profile(cls, profile: SpeedProfile) -> Steps:
        """Steps between samples. The step grade is the mean of its two ends, or, when the
        profile carries ``elevation_m``, the one whose climb over the step's distance is
        exactly the height change (``sin β = Δh/Δx``), so grade energy is exact."""
        t, v, g = profile.t_s, profile.v_mps, profile.grade
        dt = np.diff(t)
        grade = 0.5 * (g[1:] + g[:-1])
        if profile.elevation_m is not None and dt.size:
            dx = np.diff(profile.x_m)
            dh = np.diff(profile.elevation_m)
            moving = dx > 1e-9
            sin_b = np.clip(np.divide(dh, dx, out=np.zeros_like(dx), where=moving), -0.99, 0.99)
            grade = np.where(moving, sin_b / np.sqrt(1.0 - sin_b * sin_b), grade)
        return cls(
            dt_s=dt,
            v_mps=0.5 * (v[1:] + v[:-1]),
            a_mps2=np.diff(v) / dt if dt.size else dt,
            grade=grade,
        )


@dataclass(frozen=True)
class TractiveForces:
    """Force components at the wheels in N (arrays, one entry per step or point)."""

    rolling_const_n: FloatArray
    rolling_linear_n: FloatArray
    drag_n: FloatArray
    inertia_n: FloatArray
    grade_n: FloatArray

    @property
    def total_n(self) -> FloatArray:
        return (
            self.rolling_const_n
            + self.rolling_linear_n
            + self.drag_n
            + self.inertia_n
            + self.grade_n
        )


def tractive_forces(
    v_mps: ArrayLike, a_mps2: ArrayLike, grade: ArrayLike, glider: Glider
) -> TractiveForces:
    """Force components in N at speed ``v_mps``, acceleration ``a_mps2`` and grade (rise/run).

    Rolling resistance scales with ``cosβ``; it vanishes at standstill so that a
    parked vehicle needs no force.
    """
    v = np.asarray(v_mps, dtype=np.float64)
    a = np.asarray(a_mps2, dtype=np.float64)
    g = np.asarray(grade, dtype=np.float64)
    inv_hyp = 1.0 / np.sqrt(1.0 + g * g)  # cos(atan(g)); sin = g·cos
    moving = v > 0
    return TractiveForces(
        rolling_const_n=np.where(moving, glider.c0_n * inv_hyp, 0.0),
        rolling_linear_n=glider.c1_n_per_mps * v * inv_hyp,
        drag_n=glider.c2_n_per_mps2 * v * v,
        inertia_n=glider.inertial_mass_kg * a,
        grade_n=glider.mass_kg * G_MPS2 * g * inv_hyp,
    )


def road_load_n(v_mps: ArrayLike, grade: ArrayLike, glider: Glider) -> FloatArray:
    """Force in N to hold speed ``v_mps`` on ``grade``: rolling resistance, drag and grade
    (:func:`tractive_forces` without inertia), broadcasting. ``glider`` is anything with
    the :class:`~app.energy.vehicle.Glider` road-load fields (the synthesis's
    :class:`~app.synthesis.capping.TractionLimits` carries them too)."""
    f = tractive_forces(v_mps, 0.0, grade, glider)
    return f.rolling_const_n + f.rolling_linear_n + f.drag_n + f.grade_n


def glider_params(glider) -> tuple[float, ...]:
    """The road-load and mass fields :func:`tractive_force_one_n` reads, in its order
    (``glider``: a :class:`~app.energy.vehicle.Glider` or anything with its fields). A
    tuple, not an array: numba passes it to a compiled function without reference counting."""
    return tuple(float(q) for q in (glider.c0_n, glider.c1_n_per_mps, glider.c2_n_per_mps2,
                                    glider.mass_kg, glider.inertial_mass_kg))  # fmt: skip


@numba.njit(cache=True)
def tractive_force_one_n(v, a, g, par):
    """:func:`tractive_forces`' total (N) for one speed, acceleration and grade, in its
    order of operations (the same float): the compiled twin for loops over samples
    (``par``: :func:`glider_params`). With ``a = 0`` it is :func:`road_load_n`."""
    inv_hyp = 1.0 / math.sqrt(1.0 + g * g)
    rolling_const = par[0] * inv_hyp if v > 0 else 0.0
    total = rolling_const + par[1] * v * inv_hyp
    total = total + par[2] * v * v
    total = total + par[4] * a
    return total + par[3] * G_MPS2 * g * inv_hyp


def tractive_power_w(
    v_mps: ArrayLike, a_mps2: ArrayLike, grade: ArrayLike, glider: Glider
) -> FloatArray:
    """Tractive power at the wheels in W (positive propelling, negative braking)."""
    v = np.asarray(v_mps, dtype=np.float64)
    return tractive_forces(v, a_mps2, grade, glider).total_n * v


@dataclass(frozen=True)
class TractiveEnergy:
    """Wheel energies in J over a profile, by component and by sign of the power."""

    rolling_const_j: float
    rolling_linear_j: float
    drag_j: float
    inertia_j: float
    grade_j: float
    propel_j: float
    brake_j: float

    @property
    def rolling_j(self) -> float:
        return self.rolling_const_j + self.rolling_linear_j

    @property
    def net_j(self) -> float:
        return self.propel_j + self.brake_j


def tractive_energy(steps: Steps, glider: Glider) -> tuple[TractiveEnergy, FloatArray]:
    """Component energies and the per-step wheel power (W) of a stepped profile."""
    f = tractive_forces(steps.v_mps, steps.a_mps2, steps.grade, glider)
    vdt = steps.v_mps * steps.dt_s  # sums by einsum, not a BLAS dot (app/routing/router.py)
    p = f.total_n * steps.v_mps
    e = p * steps.dt_s
    return (
        TractiveEnergy(
            rolling_const_j=float(np.einsum("i,i->", f.rolling_const_n, vdt)),
            rolling_linear_j=float(np.einsum("i,i->", f.rolling_linear_n, vdt)),
            drag_j=float(np.einsum("i,i->", f.drag_n, vdt)),
            inertia_j=float(np.einsum("i,i->", f.inertia_n, vdt)),
            grade_j=float(np.einsum("i,i->", f.grade_n, vdt)),
            propel_j=float(e[e > 0].sum()),
            brake_j=float(e[e < 0].sum()),
        ),
        p,
    )

"""Fitting the predictive loss form (:mod:`app.energy.predictive`) for a vehicle.

The loss form is linear in ``1/η_propel``, ``η_regen``, ``l0``, ``l1`` and ``k``
(:func:`~app.energy.predictive.loss_form_terms`), so every fit here is a bounded linear
least squares (scipy's ``lsq_linear``), within the bounds that keep the closed-loop
property (``η ≤ 1``, losses ≥ 0). Two sources of data:

* :func:`fit_loss_form` — a catalogue vehicle's own full powertrain model
  (:func:`~app.energy.run_powertrain`), sampled over :func:`training_steps` (the
  thesis's mode matrix driven on grades), traction power at the terminals;
* :func:`fit_loss_form_to_measurements` — public figures for a new vehicle: battery
  (DC) energy over drive cycles, battery power at constant speeds, with any
  coefficient held at a published value (docs/energy.md says which data a user needs).

Both read the regeneration cap as given (the vehicle's published regeneration limit),
not fitted.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from app.energy.analysis import KPH, MATRIX_ACCELS_MPS2
from app.energy.powertrain import run_powertrain
from app.energy.predictive import loss_form_terms
from app.energy.tractive import Steps, tractive_power_w
from app.energy.vehicle import Predictive, Vehicle
from app.profile import SpeedProfile
from app.synthesis import DriverModel, Segment, critical_distance_m, synthesize_route

LOSS_COEFFICIENTS = ("eta_propel", "eta_regen", "loss_const_w", "loss_speed_w_s_per_m",
                     "loss_force_w_per_n2")  # fmt: skip
"""The loss form's fitted coefficients, in the order of :func:`loss_form_terms`."""
_BOUNDS = ((1.0, 2.0), (0.5, 1.0), (0.0, np.inf), (0.0, np.inf), (0.0, np.inf))
"""Bounds of the linear unknowns 1/η_propel, η_regen, l0, l1, k (η within 0.5..1)."""

TRAINING_GRADES = (-0.09, -0.06, -0.03, 0.0, 0.03, 0.06, 0.09)
TRAINING_SPEEDS_KPH = (30, 50, 70, 90, 110)
TRAINING_CRUISE_S = 20.0
TRAINING_DT_S = 0.2


@functools.cache
def training_steps() -> Steps:
    """The thesis's mode matrix on grades: 0 → v → 0 modes at 1.5/2.5/3.5 m/s², cruise
    speeds 30–110 km/h and 20 s of cruise, on each grade of −9…+9 % (3 % apart); their
    steps concatenated (0.2 s samples)."""
    parts = []
    for grade in TRAINING_GRADES:
        for accel in MATRIX_ACCELS_MPS2:
            drv = DriverModel(accel)
            for kph in TRAINING_SPEEDS_KPH:
                vc = kph * KPH
                d = critical_distance_m(vc, drv) + TRAINING_CRUISE_S * vc
                seg = Segment(d, vc, grade=grade, stop_at_end=True)
                parts.append(Steps.from_profile(synthesize_route([seg], drv, dt_s=TRAINING_DT_S)))
    return Steps(*(np.concatenate([getattr(s, f.name) for s in parts])
                   for f in dataclasses.fields(Steps)))  # fmt: skip


def default_regen_cap_w(vehicle: Vehicle) -> float:
    """The regeneration limit the predictive form caps braking at: the lower of the
    vehicle's regeneration power and battery charge limit (W)."""
    return float(min(vehicle.regen_max_power_w, vehicle.battery.max_charge_w))


def _design(steps: Steps, wheel_w: np.ndarray, cap_w: float) -> np.ndarray:
    """Per-step rows of :func:`loss_form_terms`, each multiplied by the step's duration (J)."""
    terms = loss_form_terms(wheel_w, steps.v_mps, cap_w)
    return np.column_stack(terms) * steps.dt_s[:, None]


def _solve(rows: np.ndarray, target: np.ndarray, fixed: Mapping[str, float]) -> dict[str, float]:
    """Bounded least squares for the coefficients not in ``fixed``; all five returned."""
    unknown = {"eta_propel": lambda e: 1.0 / e, "eta_regen": lambda e: e}
    cols = list(LOSS_COEFFICIENTS)
    bad = sorted(set(fixed) - set(cols))
    if bad:
        msg = f"unknown loss-form coefficient(s) {bad}; expected some of {cols}"
        raise ValueError(msg)
    x_fixed = np.array([unknown.get(c, float)(fixed[c]) if c in fixed else 0.0 for c in cols])
    free = [i for i, c in enumerate(cols) if c not in fixed]
    rhs = target - rows @ x_fixed
    lo = [_BOUNDS[i][0] for i in free]
    hi = [_BOUNDS[i][1] for i in free]
    x = x_fixed.copy()
    if free:
        # Columns scaled to unit norm (powers of ~10 kW beside forces² of ~1e6 N²), so that
        # the solver's tolerance is relative to each coefficient.
        a = rows[:, free]
        scale = np.linalg.norm(a, axis=0)
        scale[scale == 0] = 1.0
        sol = lsq_linear(a / scale, rhs, bounds=(np.multiply(lo, scale), np.multiply(hi, scale)),
                         method="bvls")  # fmt: skip
        x[free] = sol.x / scale
    return {"eta_propel": 1.0 / x[0], "eta_regen": x[1], "loss_const_w": x[2],
            "loss_speed_w_s_per_m": x[3], "loss_force_w_per_n2": x[4]}  # fmt: skip


def _with_loss_form(vehicle: Vehicle, coeffs: Mapping[str, float], cap_w: float) -> Predictive:
    return dataclasses.replace(
        vehicle.predictive, form="loss", regen_max_power_w=cap_w,
        **{k: float(v) for k, v in coeffs.items()},
    )  # fmt: skip


def fit_loss_form(
    vehicle: Vehicle, *, steps: Steps | None = None, regen_max_power_w: float | None = None
) -> Predictive:
    """The loss form fitted to ``vehicle``'s full model over ``steps`` (default
    :func:`training_steps`): least squares in W over the steps (time-weighted), on the
    terminal basis, traction only; steps beyond the motor envelope or the battery's
    power are left out. Returns the vehicle's predictive coefficients with the loss
    form's replaced (the thesis form's kept)."""
    st = training_steps() if steps is None else steps
    cap = default_regen_cap_w(vehicle) if regen_max_power_w is None else regen_max_power_w
    wheel_w = tractive_power_w(st.v_mps, st.a_mps2, st.grade, vehicle.glider)
    force = np.divide(wheel_w, st.v_mps, out=np.zeros_like(wheel_w), where=st.v_mps > 0)
    tr = run_powertrain(st.v_mps, force, vehicle)
    keep = ~(tr.over_motor | tr.over_battery)
    w = np.sqrt(st.dt_s[keep])  # rows in J per step -> W residuals weighted by time
    rows = _design(st, wheel_w, cap)[keep] / st.dt_s[keep, None] * w[:, None]
    target = (tr.terminal_w[keep] - vehicle.accessory_w) * w
    return _with_loss_form(vehicle, _solve(rows, target, {}), cap)


@dataclass(frozen=True)
class Measurement:
    """A published battery figure: the traction energy (battery DC energy minus the
    accessory's, J) the vehicle used over ``profile``."""

    profile: SpeedProfile
    traction_j: float
    label: str = ""


def steady_measurement(
    speed_mps: float, grade: float, traction_w: float, *, label: str = ""
) -> Measurement:
    """A constant-speed figure (battery traction power in W at a speed and grade, as
    ANL's D3 steady-state tests give it) as a one-minute :class:`Measurement`."""
    t = np.array([0.0, 60.0])
    prof = SpeedProfile.from_speed_trace(t, np.full(2, speed_mps), np.full(2, grade))
    return Measurement(prof, traction_w * 60.0, label or f"{speed_mps / KPH:.0f} km/h")


def fit_loss_form_to_measurements(
    vehicle: Vehicle,
    measurements: Sequence[Measurement],
    *,
    fixed: Mapping[str, float] | None = None,
    regen_max_power_w: float | None = None,
) -> Predictive:
    """The loss form fitted to public figures: each measurement is one linear equation
    (its profile's integrated terms against its traction energy), weighted by its
    relative error; only ``vehicle.glider`` is used. ``fixed`` holds coefficients at
    published values (e.g. ``{"eta_propel": 0.95, "eta_regen": 0.95}`` from a peak
    efficiency); at least as many measurements as free coefficients are needed."""
    fixed = dict(fixed or {})
    n_free = len(LOSS_COEFFICIENTS) - len(fixed)
    if len(measurements) < n_free:
        msg = f"{len(measurements)} measurements cannot fit {n_free} free coefficients"
        raise ValueError(msg)
    cap = default_regen_cap_w(vehicle) if regen_max_power_w is None else regen_max_power_w
    rows, target = [], []
    for m in measurements:
        st = Steps.from_profile(m.profile)
        wheel_w = tractive_power_w(st.v_mps, st.a_mps2, st.grade, vehicle.glider)
        scale = 1.0 / max(abs(m.traction_j), 1e-9)
        rows.append(_design(st, wheel_w, cap).sum(axis=0) * scale)
        target.append(m.traction_j * scale)
    return _with_loss_form(vehicle, _solve(np.array(rows), np.array(target), fixed), cap)

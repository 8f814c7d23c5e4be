"""Predictive terminal energy (thesis §2.7; docs/model.md §4): battery power from the glider alone.

Only the glider and a few coefficients per vehicle are needed: the traction power
at the battery terminals is predicted from the tractive power ``P = F·v`` at the
wheels, in one of two forms (``vehicle.predictive.form``):

* ``"loss"`` (the catalogue's): the powertrain's losses are *added* to the wheel power,

  ``P/η_propel`` (``P > 0``) or ``η_regen·max(P, −P_regen)`` (``P < 0``, the friction
  brakes take what is beyond the regeneration cap), ``+ l0 + l1·v + k·F²`` while moving,

  the loss terms being the constant, speed-proportional and force-squared (copper)
  losses of the thesis's own motor model (Eq. 2-11) seen from the wheels. A climb is
  charged at the marginal efficiency, not at the level-road average, so the form
  holds on grades (docs/energy.md);
* ``"thesis"`` (Moniot 2017, Eq. 2-21/2-22, the baseline): the conditional
  powertrain coefficient ``c = 1/η_state`` while propelling, ``c = η_state`` while
  regenerating, with ``η_accel`` when ``a > +deadband``, ``η_decel`` when
  ``a < −deadband`` and ``η_cruise(v)`` (linear in speed, fitted on level road) in
  between. The dead band (``accel_deadband_mps2``, 0.05 m/s² by default) keeps the
  quantization noise of 1 Hz measured cycles out of the acceleration state.

Both forms charge propulsion at ≥ 1× and credit regeneration at ≤ 1× the wheel
energy, with losses ≥ 0 (:class:`~app.energy.vehicle.Predictive` checks the bounds),
so no closed loop has negative predictive energy (docs/model.md §5). The accessory load
is *not* included: it is reported separately and added to route totals.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.energy.tractive import glider_params, tractive_force_one_n, tractive_power_w
from app.energy.vehicle import Predictive, Vehicle
from app.synthesis._jit import numba

FloatArray = NDArray[np.float64]

STATE_DECEL, STATE_CRUISE, STATE_ACCEL = -1, 0, 1


def vehicle_state(a_mps2: ArrayLike, deadband_mps2: float) -> NDArray[np.int8]:
    """−1 decelerating, 0 cruising, +1 accelerating (sign beyond the dead band)."""
    a = np.asarray(a_mps2, dtype=np.float64)
    return (np.where(a > deadband_mps2, 1, 0) - np.where(a < -deadband_mps2, 1, 0)).astype(np.int8)


def eta_cruise(v_mps: ArrayLike, coeffs: Predictive) -> FloatArray:
    """Thesis form: cruise efficiency ``η_cruise(v)`` (linear in m/s, clipped to its bounds)."""
    v = np.asarray(v_mps, dtype=np.float64)
    eta = coeffs.cruise_intercept + coeffs.cruise_slope_per_mps * v
    return np.clip(eta, coeffs.cruise_min, coeffs.cruise_max)


def powertrain_coefficient(
    tractive_w: ArrayLike, v_mps: ArrayLike, a_mps2: ArrayLike, coeffs: Predictive
) -> FloatArray:
    """Thesis form: the conditional powertrain coefficient ``c`` (Eq. 2-22), dimensionless."""
    p = np.asarray(tractive_w, dtype=np.float64)
    state = vehicle_state(a_mps2, coeffs.accel_deadband_mps2)
    eta = np.where(
        state > 0,
        coeffs.eta_accel,
        np.where(state < 0, coeffs.eta_decel, eta_cruise(v_mps, coeffs)),
    )
    return np.where(p > 0, 1.0 / eta, eta)


def loss_form_terms(
    tractive_w: ArrayLike, v_mps: ArrayLike, regen_max_power_w: float
) -> tuple[FloatArray, ...]:
    """Loss form: the terms its coefficients multiply, W each per unit coefficient:
    propelling power ``P⁺``, regenerated power ``max(P, −P_regen)⁻``, and while moving
    1, ``v`` and ``F²`` (the force of the power the powertrain handles, ``F = P_c/v``).
    The predicted power is ``P⁺/η_propel + η_regen·P_c⁻ + l0 + l1·v + k·F²``; fits
    (:mod:`app.energy.fit`) are linear least squares over these terms."""
    p = np.asarray(tractive_w, dtype=np.float64)
    v = np.asarray(v_mps, dtype=np.float64)
    p_c = np.maximum(p, -regen_max_power_w)
    moving = v > 0
    f = np.divide(p_c, v, out=np.zeros(np.broadcast(p_c, v).shape), where=moving)
    return (np.maximum(p_c, 0.0), np.minimum(p_c, 0.0), moving.astype(np.float64),
            np.where(moving, v, 0.0), f * f)  # fmt: skip


def predictive_traction_w(
    tractive_w: ArrayLike, v_mps: ArrayLike, a_mps2: ArrayLike, coeffs: Predictive
) -> FloatArray:
    """Predicted traction power at the battery terminals, W, from the wheel power (W),
    speed (m/s) and acceleration (m/s², the thesis form's state), in ``coeffs.form``."""
    p = np.asarray(tractive_w, dtype=np.float64)
    if coeffs.form == "thesis":
        return p * powertrain_coefficient(p, v_mps, a_mps2, coeffs)
    v = np.asarray(v_mps, dtype=np.float64)
    p_c = np.maximum(p, -coeffs.regen_max_power_w)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(v > 0, p_c / v, 0.0)
    loss = (
        coeffs.loss_const_w + coeffs.loss_speed_w_s_per_m * v + coeffs.loss_force_w_per_n2 * f * f
    )
    traction = np.where(p_c > 0, p_c / coeffs.eta_propel, p_c * coeffs.eta_regen)
    return traction + np.where(v > 0, loss, 0.0)


def predictive_power_w(
    v_mps: ArrayLike,
    a_mps2: ArrayLike,
    grade: ArrayLike,
    vehicle: Vehicle,
    *,
    coeffs: Predictive | None = None,
) -> FloatArray:
    """Predicted traction power at the battery terminals, W, for arrays of any shape.

    Vectorized over its (broadcastable) inputs, so the cruise power of thousands
    of edges is one call: ``predictive_power_w(v_limit_mps, 0.0, grade, vehicle)``;
    multiply by ``length_m / v_mps`` for the edge energy in J. Accessory load
    excluded. ``coeffs`` overrides the vehicle's own coefficients (to test one
    vehicle's coefficients on another, or the thesis form: ``coeffs.as_form("thesis")``).
    """
    c = vehicle.predictive if coeffs is None else coeffs
    v, a, g = np.broadcast_arrays(
        np.asarray(v_mps, dtype=np.float64),
        np.asarray(a_mps2, dtype=np.float64),
        np.asarray(grade, dtype=np.float64),
    )
    p = tractive_power_w(v, a, g, vehicle.glider)
    return predictive_traction_w(p, v, a, c)


@dataclass(frozen=True)
class PredictivePower:
    """A vehicle's battery power, W: the predictive traction power plus its accessory load,
    as a numpy function of speed (m/s), acceleration (m/s²) and grade (broadcasting) and,
    for compiled loops over samples, as :func:`power_one_w` on :attr:`params`."""

    vehicle: Vehicle

    def __call__(self, v_mps, a_mps2, grade) -> FloatArray:
        return predictive_power_w(v_mps, a_mps2, grade, self.vehicle) + self.vehicle.accessory_w

    @functools.cached_property
    def params(self) -> tuple[float, ...]:
        """The scalars :func:`power_one_w` reads: the glider's (:func:`glider_params`), the
        accessory load, the form (0 loss, 1 thesis) and that form's coefficients (one
        length for both). A tuple: numba passes it without reference counting."""
        c = self.vehicle.predictive
        if c.form == "loss":
            form = (0.0, c.eta_propel, c.eta_regen, c.loss_const_w, c.loss_speed_w_s_per_m,
                    c.loss_force_w_per_n2, c.regen_max_power_w, 0.0)  # fmt: skip
        else:
            form = (1.0, c.eta_accel, c.eta_decel, c.cruise_intercept, c.cruise_slope_per_mps,
                    c.cruise_min, c.cruise_max, c.accel_deadband_mps2)  # fmt: skip
        return glider_params(self.vehicle.glider) + tuple(
            float(q) for q in (self.vehicle.accessory_w, *form)
        )


@numba.njit(cache=True)
def power_one_w(v, a, g, par):
    """:class:`PredictivePower` for one speed, acceleration and grade, by the numpy
    functions' order of operations (the same float): the compiled twin of
    :func:`predictive_power_w` plus the accessory load (``par``: its ``params``)."""
    p = tractive_force_one_n(v, a, g, par) * v
    if par[6] == 0.0:  # loss form
        p_c = max(p, -par[12])
        f = p_c / v if v > 0 else 0.0
        traction = p_c / par[7] if p_c > 0 else p_c * par[8]
        if v > 0:
            traction = traction + (par[9] + par[10] * v + par[11] * f * f)
        return traction + par[5]
    db = par[13]
    if a > db:
        eta = par[7]
    elif a < -db:
        eta = par[8]
    else:
        eta = min(max(par[9] + par[10] * v, par[11]), par[12])
    return p * (1.0 / eta if p > 0 else eta) + par[5]

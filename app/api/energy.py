"""``POST /energy``: tractive, full-powertrain and predictive energy of a speed trace.

Schemas and translation only; the physics is in :mod:`app.energy`.
"""

from __future__ import annotations

import math
from typing import Literal

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.api.errors import BODY_ERRORS, InputError
from app.energy import (
    EnergyResult,
    UnknownVehicleError,
    Vehicle,
    evaluate,
    load_cycle,
    load_vehicle,
)
from app.profile import SpeedProfile

router = APIRouter(tags=["energy"])

MAX_SAMPLES = 2_000_000
"""Longest trace accepted (55 h at 10 Hz)."""


class Strict(BaseModel):
    """A request body: unknown fields are a 422 (a misspelt option is not ignored), and
    NaN or Infinity is refused as "not a finite number", not by a range check."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ProfileIn(Strict):
    t_s: list[float] = Field(min_length=2, max_length=MAX_SAMPLES, description="times, s")
    v_mps: list[float] = Field(min_length=2, max_length=MAX_SAMPLES, description="speeds, m/s")
    grade: list[float] | None = Field(
        default=None, description="grade per sample, rise over run (default level)"
    )


class EnergyRequest(Strict):
    vehicle: str = Field(description="catalogue name, see GET /vehicles")
    profile: ProfileIn | None = None
    cycle: Literal["udds", "udds505", "hwfet"] | None = None

    @model_validator(mode="after")
    def _one_source(self) -> EnergyRequest:
        if (self.profile is None) == (self.cycle is None):
            msg = "give exactly one of 'profile' or 'cycle'"
            raise ValueError(msg)
        return self


class TractiveOut(BaseModel):
    propel: float
    brake: float
    net: float
    rolling: float
    drag: float
    inertia: float
    grade: float


class EnergyOut(BaseModel):
    distance_m: float
    time_s: float
    tractive_kj: TractiveOut
    terminal_kj: float = Field(
        description="full model at the battery terminals, accessory included"
    )
    internal_kj: float = Field(description="inside the battery (terminal + I²R loss)")
    predictive_kj: float = Field(description="predictive terminal energy, traction only")
    accessory_kj: float
    friction_brake_kj: float
    soc_start: float
    soc_end: float
    feasible: bool = Field(description="false when the vehicle cannot follow the trace")
    message: str = Field(description="why the trace is infeasible, empty otherwise")


def vehicle_or_422(name: str, field: str = "vehicle", location: str = "body") -> Vehicle:
    """The catalogue vehicle, or a 422 naming ``field`` (in the body, or ``location``)."""
    try:
        return load_vehicle(name)
    except UnknownVehicleError as exc:
        raise InputError(field, str(exc), location=location) from exc


def energy_out(result: EnergyResult) -> EnergyOut:
    t = result.tractive
    kj = 1e-3
    return EnergyOut(
        distance_m=result.distance_m,
        time_s=result.time_s,
        tractive_kj=TractiveOut(
            propel=t.propel_j * kj,
            brake=t.brake_j * kj,
            net=t.net_j * kj,
            rolling=t.rolling_j * kj,
            drag=t.drag_j * kj,
            inertia=t.inertia_j * kj,
            grade=t.grade_j * kj,
        ),
        terminal_kj=result.terminal_j * kj,
        internal_kj=result.internal_j * kj,
        predictive_kj=result.predictive_j * kj,
        accessory_kj=result.accessory_j * kj,
        friction_brake_kj=result.friction_brake_j * kj,
        soc_start=result.soc_start,
        soc_end=result.soc_end,
        feasible=result.feasible,
        message=result.message,
    )


def _profile(p: ProfileIn) -> SpeedProfile:
    n = len(p.t_s)
    if len(p.v_mps) != n:
        raise InputError("profile.v_mps", f"v_mps has {len(p.v_mps)} samples but t_s has {n}")
    if p.grade is not None and len(p.grade) != n:
        raise InputError("profile.grade", f"grade has {len(p.grade)} samples but t_s has {n}")
    for name, arr in (("t_s", p.t_s), ("v_mps", p.v_mps), ("grade", p.grade or [])):
        bad = next((i for i, x in enumerate(arr) if not math.isfinite(x)), None)
        if bad is not None:
            raise InputError(f"profile.{name}.{bad}", f"{name}[{bad}] is not a finite number")
    bad = next((i for i in range(1, n) if p.t_s[i] <= p.t_s[i - 1]), None)
    if bad is not None:
        msg = f"t_s must be strictly increasing: t_s[{bad}] = {p.t_s[bad]} ≤ t_s[{bad - 1}]"
        raise InputError(f"profile.t_s.{bad}", msg)
    bad = next((i for i, x in enumerate(p.v_mps) if x < 0), None)
    if bad is not None:
        raise InputError(f"profile.v_mps.{bad}", f"v_mps[{bad}] = {p.v_mps[bad]} is negative")
    bad = next((i for i, x in enumerate(p.grade or []) if abs(x) > 1.0), None)
    if bad is not None:
        raise InputError(f"profile.grade.{bad}", f"grade[{bad}] = {p.grade[bad]} exceeds ±1 (45°)")
    return SpeedProfile.from_speed_trace(p.t_s, p.v_mps, p.grade)


@router.post("/energy", response_model=EnergyOut, responses=BODY_ERRORS)
def energy(req: EnergyRequest) -> EnergyOut:
    """Energy of a speed trace (or an EPA cycle) for a catalogue vehicle.

    ``terminal_kj`` includes the accessory load; ``predictive_kj`` is traction
    only, so ``predictive_kj + accessory_kj`` is its predictive counterpart. A
    trace beyond the vehicle's motor or battery power is computed as asked and
    flagged with ``feasible: false`` and a ``message``.
    """
    vehicle = vehicle_or_422(req.vehicle)
    if req.cycle is not None:
        profile = load_cycle(req.cycle)
    else:
        assert req.profile is not None
        profile = _profile(req.profile)
    return energy_out(evaluate(profile, vehicle))

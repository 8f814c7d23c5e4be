"""``POST /synthesize``: a route plan into a synthesized speed profile.

Schemas and translation only; the physics is in :mod:`app.synthesis`.
"""

from __future__ import annotations

from dataclasses import replace

import orjson
from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import BaseModel, Field, model_validator

from app import deadline
from app.api.deps import MaxAccelBody
from app.api.energy import EnergyOut, Strict, energy_out, vehicle_or_422
from app.api.errors import BODY_ERRORS, InputError
from app.energy import evaluate
from app.energy.traction import traction_limits
from app.profile import SpeedProfile
from app.synthesis import (
    DriverModel,
    Segment,
    UnreachableDurationError,
    solve_cruise_speed,
    synthesize_route,
)
from app.synthesis.driver import MaxAccel
from app.synthesis.trajectory import ProfileTooLongError

router = APIRouter(tags=["synthesis"])

MAX_SEGMENTS = 5000
"""Longest route plan accepted, in segments (a 500 km route of 100 m edges)."""

KPH_PER_MPS = 3.6
MIB = 1 << 20
JSON_BYTES_PER_SAMPLE = 100
"""Size of one profile sample in the JSON answer (five numbers), bytes, rounded up: what
the response limit is checked against before the profile is synthesized."""


def check_samples(n_samples: float, limit_bytes: int, *, field: str = "dt_s") -> None:
    """A 422 on ``field`` when ``n_samples`` profile samples would not fit the answer."""
    size = n_samples * JSON_BYTES_PER_SAMPLE
    if size > limit_bytes:
        msg = (
            f"the profile would have about {int(n_samples)} samples ({size / MIB:.0f} MiB of "
            f"JSON), over the response limit of {limit_bytes / MIB:.0f} MiB: use a larger "
            "dt_s or a shorter route"
        )
        raise InputError(field, msg)


class SegmentIn(Strict):
    length_m: float = Field(ge=0, le=1_000_000, description="segment length, m")
    speed_kph: float = Field(ge=1, le=250, description="speed limit, km/h (1 to 250)")
    grade: float = Field(default=0.0, ge=-0.5, le=0.5, description="rise over run")
    stop_at_end: bool = Field(default=False, description="the vehicle stops at the segment's end")
    dwell_s: float = Field(default=0.0, ge=0, le=3600, description="time standing at that stop, s")

    @model_validator(mode="after")
    def _dwell_needs_stop(self) -> SegmentIn:
        if self.dwell_s > 0 and not self.stop_at_end:
            msg = "dwell_s > 0 needs stop_at_end: true"
            raise ValueError(msg)
        return self


class SynthesizeRequest(Strict):
    segments: list[SegmentIn] = Field(
        min_length=1,
        max_length=MAX_SEGMENTS,
        description=f"the route in driving order, 1 to {MAX_SEGMENTS} segments",
    )
    max_accel: MaxAccelBody = MaxAccel.DEFAULT_MPS2
    duration_s: float | None = Field(
        default=None,
        gt=0,
        le=86_400,
        description="optional: prescribed duration of a single stop-to-stop mode, s (§1.7)",
    )
    dt_s: float = Field(default=0.1, ge=0.01, le=1.0, description="sampling step, s")
    vehicle_limits: bool = Field(
        default=True,
        description="with a vehicle: cap the driver's wish by what the vehicle can deliver "
        "(motor, battery, drivetrain); false: the Calibrated Hill Model's wish alone",
    )
    vehicle: str | None = Field(
        default=None, description="optional catalogue vehicle: adds the energy of the profile"
    )


class Samples(BaseModel):
    t_s: list[float]
    x_m: list[float]
    v_mps: list[float]
    a_mps2: list[float]
    grade: list[float]

    @classmethod
    def of(cls, profile: SpeedProfile) -> Samples:
        """The profile's sample arrays as JSON lists (also used by /route's ``profile``)."""
        return cls(
            t_s=profile.t_s.tolist(),
            x_m=profile.x_m.tolist(),
            v_mps=profile.v_mps.tolist(),
            a_mps2=profile.a_mps2.tolist(),
            grade=profile.grade.tolist(),
        )


class SynthesizeResponse(BaseModel):
    time_s: float
    distance_m: float
    peak_speed_kph: float
    rms_speed_kph: float
    mean_positive_accel_mps2: float
    peak_isp_m2ps3: float
    stops: int = Field(description="planned stops, the final one included")
    dwell_s: float = Field(description="total time standing at stops, s")
    cruise_speed_kph: float | None = Field(
        default=None, description="the solved cruise speed when duration_s was given"
    )
    limited_s: float = Field(
        default=0.0, description="time driven at the vehicle's limit (with a vehicle), s"
    )
    delay_s: float = Field(
        default=0.0, description="time the vehicle's limits add to the driver's wish, s"
    )
    stalls: list[dict[str, float]] = Field(
        default_factory=list,
        description="where the vehicle cannot drive the plan (x_m, grade): a grade beyond "
        "what it can start on; that stop-to-stop part is the wish",
    )
    samples: Samples
    energy: EnergyOut | None = Field(default=None, description="when a vehicle was given")


def _segments(req: SynthesizeRequest) -> list[Segment]:
    return [
        Segment(
            s.length_m,
            s.speed_kph / KPH_PER_MPS,
            grade=s.grade,
            stop_at_end=s.stop_at_end,
            dwell_s=s.dwell_s,
        )
        for s in req.segments
    ]


def _constrain(
    req: SynthesizeRequest, segments: list[Segment], driver: DriverModel
) -> tuple[list[Segment], float]:
    """Replace every limit by the cruise speed that meets ``duration_s`` (one stop-to-stop mode)."""
    if any(s.stop_at_end for s in segments[:-1]):
        msg = "duration_s constrains a single stop-to-stop mode: only the last segment may stop"
        raise InputError("duration_s", msg)
    if any(s.dwell_s > 0 for s in segments):
        raise InputError("duration_s", "duration_s cannot be combined with dwell_s")
    distance_m = sum(s.length_m for s in segments)
    if distance_m <= 0:
        raise InputError("segments", "duration_s needs a route of positive length")
    cap_mps = min(s.speed_limit_mps for s in segments)
    assert req.duration_s is not None
    try:
        vc = solve_cruise_speed(distance_m, req.duration_s, driver, max_cruise_mps=cap_mps)
    except UnreachableDurationError as exc:
        raise InputError("duration_s", str(exc)) from exc
    return [replace(s, speed_limit_mps=vc) for s in segments], vc


def _response(profile: SpeedProfile, cruise_mps: float | None) -> SynthesizeResponse:
    return SynthesizeResponse(
        time_s=profile.duration_s,
        distance_m=profile.distance_m,
        peak_speed_kph=profile.peak_speed_mps * KPH_PER_MPS,
        rms_speed_kph=profile.rms_speed_mps * KPH_PER_MPS,
        mean_positive_accel_mps2=profile.mean_positive_accel_mps2,
        peak_isp_m2ps3=float(profile.isp_m2ps3.max()),
        stops=int(profile.meta.get("stops", 0)),
        dwell_s=float(profile.meta.get("dwell_s", 0.0)),
        cruise_speed_kph=None if cruise_mps is None else cruise_mps * KPH_PER_MPS,
        limited_s=float(profile.meta.get("limited_s", 0.0)),
        delay_s=float(profile.meta.get("delay_s", 0.0)),
        stalls=[{"x_m": x, "grade": g} for x, g in profile.meta.get("stalls", ())],
        samples=Samples.of(profile),
    )


def synthesize_request(
    req: SynthesizeRequest, max_samples: float = float("inf")
) -> tuple[SpeedProfile, float | None]:
    """Validate and run a synthesis request; :class:`InputError` for impossible requests
    (and for profiles of more than ``max_samples`` samples, checked first on the least
    time the plan can take: every segment at its limit, plus the dwells)."""
    driver = req.max_accel.driver()
    segments = _segments(req)
    cruise_mps = None
    if req.duration_s is not None:
        segments, cruise_mps = _constrain(req, segments, driver)
    if sum(s.length_m for s in segments) <= 0:
        raise InputError("segments", "the route has zero total length")
    least_s = sum(s.length_m / s.speed_limit_mps + s.dwell_s for s in segments)
    if least_s / req.dt_s > max_samples:
        check_samples(least_s / req.dt_s, int(max_samples * JSON_BYTES_PER_SAMPLE))
    deadline.check("synthesizing")
    traction = None
    if req.vehicle is not None and req.vehicle_limits:
        traction = traction_limits(vehicle_or_422(req.vehicle))
    try:
        profile = synthesize_route(segments, driver, dt_s=req.dt_s, traction=traction)
    except ProfileTooLongError as exc:
        raise InputError("dt_s", str(exc)) from exc
    return profile, cruise_mps


@router.post("/synthesize", response_model=SynthesizeResponse, responses=BODY_ERRORS)
def synthesize(req: SynthesizeRequest, request: Request) -> Response:
    """Synthesize the speed profile of a route plan driven from rest to rest.

    Every segment is driven at its speed limit where there is room, with the
    Calibrated Hill Model's accelerations out of each stop and decelerations
    into the next (and into slower segments). With ``duration_s`` the cruise
    speed is solved instead so that the mode lasts exactly that long (the driver's
    wish: with a vehicle that cannot follow it, the profile takes longer). With a
    ``vehicle``, the wish is capped by what it can deliver unless ``vehicle_limits``
    is false.
    """
    limit = request.app.state.settings.max_response_bytes
    vehicle = vehicle_or_422(req.vehicle) if req.vehicle is not None else None
    profile, cruise_mps = synthesize_request(req, limit / JSON_BYTES_PER_SAMPLE)
    check_samples(len(profile.t_s), limit)
    deadline.check("evaluating the profile")
    out = _response(profile, cruise_mps)
    if vehicle is not None:
        out.energy = energy_out(evaluate(profile, vehicle))
    deadline.check("writing the answer")
    # Serialized here, on the worker thread, not on the event loop (a large answer
    # rendered there stalls every other request, /health included).
    return Response(orjson.dumps(out.model_dump()), media_type="application/json")

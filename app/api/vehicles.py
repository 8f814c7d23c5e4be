"""``GET /vehicles``: the vehicle catalogue with every parameter and its source."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel

from app.energy import list_vehicles, load_vehicle

router = APIRouter(tags=["energy"])


class VehicleOut(BaseModel):
    name: str
    description: str
    parameters: dict[str, Any]


class VehiclesResponse(BaseModel):
    vehicles: list[VehicleOut]


@router.get("/vehicles", response_model=VehiclesResponse)
def vehicles() -> VehiclesResponse:
    """Every catalogue vehicle: its data file's parameters, each with value, unit and source."""
    out = []
    for name in list_vehicles():
        v = load_vehicle(name)
        params = {k: val for k, val in v.parameters.items() if k != "description"}
        out.append(VehicleOut(name=name, description=v.description, parameters=params))
    return VehiclesResponse(vehicles=out)

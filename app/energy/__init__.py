"""Energy models (docs/model.md §2–4): tractive, full BEV powertrain, predictive terminal energy.

Public entry points for the routing and HTTP layers:

* :func:`load_vehicle`, :func:`list_vehicles` — the vehicle catalogue (YAML data files);
* :func:`evaluate` — every energy figure of a :class:`~app.profile.SpeedProfile`;
* :func:`predictive_power_w` — vectorized predicted terminal power (per edge, per sample),
  :func:`with_predictive_form` — a vehicle with the thesis's form (the baseline);
* :func:`tractive_power_w` — vectorized wheel power;
* :func:`load_cycle` — the EPA UDDS / UDDS-505 / HWFET cycles from FASTSim.
"""

from app.energy.cycles import CYCLES, load_cycle
from app.energy.evaluate import EnergyResult, evaluate
from app.energy.powertrain import PowertrainTrace, run_powertrain
from app.energy.predictive import (
    PredictivePower,
    eta_cruise,
    powertrain_coefficient,
    predictive_power_w,
    predictive_traction_w,
)
from app.energy.tractive import Steps, TractiveEnergy, tractive_energy, tractive_power_w
from app.energy.vehicle import (
    Glider,
    Predictive,
    UnknownVehicleError,
    Vehicle,
    list_vehicles,
    load_vehicle,
    vehicle_from_dict,
    with_predictive_form,
)

__all__ = [
    "CYCLES",
    "EnergyResult",
    "Glider",
    "PowertrainTrace",
    "Predictive",
    "PredictivePower",
    "Steps",
    "TractiveEnergy",
    "UnknownVehicleError",
    "Vehicle",
    "eta_cruise",
    "evaluate",
    "list_vehicles",
    "load_cycle",
    "load_vehicle",
    "powertrain_coefficient",
    "predictive_power_w",
    "predictive_traction_w",
    "run_powertrain",
    "tractive_energy",
    "tractive_power_w",
    "vehicle_from_dict",
    "with_predictive_form",
]

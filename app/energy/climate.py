"""Payload and climate: the vehicle a trip actually drives.

:func:`with_conditions` gives a catalogue vehicle carrying ``payload_kg`` and, with an
``ambient_c``, the heating or cooling its cabin needs. The copy goes everywhere the
vehicle goes (synthesis limits, weights, every energy model), under a name of its own so
that the router's weight sets keep conditions apart.

**Payload.** Added to the mass (and to the inertial mass: a load does not rotate), and
the rolling resistance, proportional to the weight on the tyres, grows with it; the
aerodynamic drag does not change. For a coast-down vehicle (A, B, C) the mass-
proportional A and B are scaled alike.

**Climate** (the vehicle file's ``hvac`` block). The cabin is kept comfortable against a
steady heat balance: below a heating balance point ``heat_below_c`` the cabin loses
``ua_w_per_k · (heat_below_c − T)``, above ``cool_above_c`` it gains
``ua_w_per_k · (T − cool_above_c)``; between them the occupants, the sun and the
electronics keep it comfortable without the heater or the compressor. The electric power
is that load over the system's coefficient of performance (a resistive heater's is 1, a
heat pump's above 1), capped at its rating, plus a blower while either runs. It is added
to the vehicle's constant accessory load for the whole trip (a steady-state model: the
first minutes of warming a cold-soaked cabin need more). Without ``ambient_c`` the
accessory stays the file's constant.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from app.energy.vehicle import Glider, Vehicle, _num

PAYLOAD_STEP_KG = 10.0
"""Payloads are taken to the nearest 10 kg (0.6 % of a Leaf's mass), ambient temperatures
to the nearest 1 °C: each distinct vehicle is a weight set of its own."""
AMBIENT_STEP_C = 1.0
MAX_PAYLOAD_KG = 1000.0
"""The largest payload accepted (kg): more than any catalogue car's rated load."""


@dataclass(frozen=True)
class Hvac:
    """A vehicle's cabin heating and cooling (see the module docstring)."""

    ua_w_per_k: float
    heat_below_c: float
    cool_above_c: float
    heat_cop: float
    cool_cop: float
    max_heat_w: float
    max_cool_w: float
    blower_w: float

    def power_w(self, ambient_c: float) -> float:
        """Electric power of the HVAC at a steady ambient temperature, W."""
        heat = self.ua_w_per_k * max(0.0, self.heat_below_c - ambient_c)
        cool = self.ua_w_per_k * max(0.0, ambient_c - self.cool_above_c)
        power = min(heat / self.heat_cop, self.max_heat_w) + min(cool / self.cool_cop,
                                                                 self.max_cool_w)  # fmt: skip
        return power + (self.blower_w if heat > 0.0 or cool > 0.0 else 0.0)


_HVAC_KEYS = {
    "ua_w_per_k": "W/K",
    "heat_below_c": "degC",
    "cool_above_c": "degC",
    "heat_cop": "1",
    "cool_cop": "1",
    "max_heat_w": "W",
    "max_cool_w": "W",
    "blower_w": "W",
}


def hvac_of(vehicle: Vehicle) -> Hvac | None:
    """The vehicle file's ``hvac`` block (None if it has none)."""
    block = vehicle.parameters.get("hvac")
    if block is None:
        return None
    values = {k: _num(block.get(k), f"hvac.{k}", unit) for k, unit in _HVAC_KEYS.items()}
    if values["heat_below_c"] > values["cool_above_c"]:
        msg = "hvac.heat_below_c must not be above hvac.cool_above_c"
        raise ValueError(msg)
    if min(values["heat_cop"], values["cool_cop"]) <= 0.0:
        msg = "hvac: the coefficients of performance must be > 0"
        raise ValueError(msg)
    return Hvac(**values)


def _loaded(glider: Glider, payload_kg: float) -> Glider:
    scale = (glider.mass_kg + payload_kg) / glider.mass_kg
    return dataclasses.replace(
        glider,
        mass_kg=glider.mass_kg + payload_kg,
        inertial_mass_kg=glider.inertial_mass_kg + payload_kg,
        c0_n=glider.c0_n * scale,
        c1_n_per_mps=glider.c1_n_per_mps * scale,
    )


def with_conditions(
    vehicle: Vehicle, *, payload_kg: float = 0.0, ambient_c: float | None = None
) -> Vehicle:
    """``vehicle`` carrying ``payload_kg`` (kg, 0–:data:`MAX_PAYLOAD_KG`) at ``ambient_c``
    (°C; None: the file's constant accessory), named ``"<name>+<kg>kg@<°C>C"`` (the
    parts that apply). Raises ValueError for values out of range or a vehicle without an
    ``hvac`` block asked for a temperature."""
    if not 0.0 <= payload_kg <= MAX_PAYLOAD_KG or math.isnan(payload_kg):
        msg = f"payload_kg must be within 0..{MAX_PAYLOAD_KG:g}, got {payload_kg}"
        raise ValueError(msg)
    payload = round(payload_kg / PAYLOAD_STEP_KG) * PAYLOAD_STEP_KG
    name = vehicle.name + (f"+{payload:g}kg" if payload > 0 else "")
    out = vehicle
    if payload > 0:
        out = dataclasses.replace(out, glider=_loaded(vehicle.glider, payload))
    if ambient_c is not None:
        if not -50.0 <= ambient_c <= 60.0 or math.isnan(ambient_c):
            msg = f"ambient_c must be within -50..60 °C, got {ambient_c}"
            raise ValueError(msg)
        hvac = hvac_of(vehicle)
        if hvac is None:
            msg = f"vehicle {vehicle.name!r} has no hvac data: ambient_c cannot be applied"
            raise ValueError(msg)
        temp = round(ambient_c / AMBIENT_STEP_C) * AMBIENT_STEP_C
        name += f"@{temp:g}C"
        out = dataclasses.replace(out, accessory_w=vehicle.accessory_w + hvac.power_w(temp))
    return out if out is vehicle else dataclasses.replace(out, name=name)

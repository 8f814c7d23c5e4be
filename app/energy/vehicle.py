"""Vehicles as data: the glider, the powertrain and the predictive coefficients.

A vehicle is one YAML file in ``app/energy/vehicles/``. Every number in it is a
mapping ``{value: ..., unit: ..., source: ...}`` so that its provenance travels
with it; :func:`load_vehicle` checks the unit against the one the model expects
and builds the frozen dataclasses below. SI units inside: kg, m, s, N, W, J, V.

Two road-load forms are accepted (``glider.road_load``):

* ``physical``: mass, Cd, frontal area, rolling coefficients c0 (–) and c1 (s/m):
  ``F = m·g·cosβ·(c0 + c1·v) + ½·ρ·Cd·A·v² + m·g·sinβ + m_i·a``;
* ``coastdown``: EPA target coefficients A (N), B (N·s/m), C (N·s²/m²):
  ``F = cosβ·(A + B·v) + C·v² + m·g·sinβ + m_i·a``.

Two motor-loss forms (``motor.losses``): the thesis's loss coefficients
``P_loss = kc·T² + ki·ω + kw·ω³ + C`` (optionally scaled from a reference motor,
thesis Eq. 2-12), or an efficiency table over the fraction of peak output power
(as FASTSim gives its motors). The final drive is either a torque loss (a
fraction of the motor's peak torque, thesis Eq. 2-7) or a constant efficiency,
and the battery either an internal resistance ``R = κ·V²/E`` (thesis Eq. 2-14)
or a constant efficiency.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

G_MPS2 = 9.80665
"""Standard gravity, m/s²."""

VEHICLES_DIR = Path(__file__).with_name("vehicles")


class UnknownVehicleError(KeyError):
    """No vehicle file of that name in the catalogue."""

    def __init__(self, name: str, available: list[str]) -> None:
        super().__init__(name)
        self.name = name
        self.available = available

    def __str__(self) -> str:
        return f"unknown vehicle {self.name!r}; available: {', '.join(self.available)}"


@dataclass(frozen=True)
class Glider:
    """Road load and inertia. ``c0_n``, ``c1_n_per_mps`` and ``c2_n_per_mps2`` are the
    level-road coast-down equivalents (N, N·s/m, N·s²/m²) whichever form the file used."""

    mass_kg: float
    inertial_mass_kg: float
    wheel_radius_m: float
    c0_n: float
    c1_n_per_mps: float
    c2_n_per_mps2: float
    road_load_form: str


@dataclass(frozen=True)
class Motor:
    max_torque_nm: float
    max_power_w: float
    loss_form: str  # "coefficients" or "efficiency_table"
    kc_w_per_nm2: float = 0.0
    ki_w_s: float = 0.0
    kw_w_s3: float = 0.0
    const_w: float = 0.0
    eff_power_frac: tuple[float, ...] = ()
    eff_values: tuple[float, ...] = ()

    @property
    def base_speed_radps(self) -> float:
        return self.max_power_w / self.max_torque_nm


@dataclass(frozen=True)
class ChargeCurve:
    """Charging power against state of charge, piecewise linear (W at SoC in %)."""

    soc_pct: tuple[float, ...]
    power_w: tuple[float, ...]

    def __post_init__(self) -> None:
        soc, power = self.soc_pct, self.power_w
        if len(soc) != len(power) or len(soc) < 2:
            msg = "a charging curve needs as many powers as SoC points, at least two"
            raise ValueError(msg)
        if soc[0] != 0.0 or soc[-1] != 100.0 or any(b <= a for a, b in itertools.pairwise(soc)):
            msg = f"a charging curve's soc_pct must rise from 0 to 100, got {list(soc)}"
            raise ValueError(msg)
        if any(not 0.0 <= x < math.inf for x in power) or max(power) <= 0.0:
            msg = f"a charging curve's powers must be finite, >= 0 and not all 0, got {list(power)}"
            raise ValueError(msg)

    @property
    def peak_w(self) -> float:
        return max(self.power_w)

    def power_at_w(self, soc_pct):
        """The curve's power at ``soc_pct`` (a number or an array), W."""
        return np.interp(soc_pct, self.soc_pct, self.power_w)


@dataclass(frozen=True)
class Charging:
    """How the vehicle charges: its AC and DC curves and its connectors (OSM ``socket:*``
    names: ``type1``, ``type2``, ``chademo``, ``type1_combo``, ``type2_combo``, ...)."""

    ac: ChargeCurve
    dc: ChargeCurve
    connectors: tuple[str, ...]


@dataclass(frozen=True)
class Battery:
    """The pack. ``capacity_j`` is the nominal energy of the resistance model (thesis Eq.
    2-14); ``usable_j`` is the window the state of charge runs over (0–100 % on the
    dash). ``charge_limit_share`` at ``charge_limit_soc_pct`` is the charge-power limit
    against SoC as a share of ``max_charge_w`` (piecewise linear; ~1 where it does not
    bind, falling towards 0 at full): it caps regeneration near full."""

    capacity_j: float
    form: str  # "resistance" or "efficiency"
    voltage_v: float = 0.0
    resistance_ohm: float = 0.0
    efficiency: float = 1.0
    max_discharge_w: float = math.inf
    max_charge_w: float = math.inf
    soc_start: float = 0.9
    usable_j: float = math.nan
    charge_limit_soc_pct: tuple[float, ...] = (0.0, 100.0)
    charge_limit_share: tuple[float, ...] = (1.0, 1.0)


PREDICTIVE_FORMS = ("loss", "thesis")
"""Forms of the predictive terminal energy (``predictive.form`` in a vehicle file)."""


@dataclass(frozen=True)
class Predictive:
    """Coefficients of the predictive terminal energy (docs/model.md §4), in one of two forms.

    ``"loss"`` (the catalogue's form): the battery traction power is the wheel power
    through a marginal efficiency plus the powertrain's losses,
    ``P/η_propel`` (``η_regen·P`` while braking, above ``−regen_max_power_w``) ``+
    loss_const_w + loss_speed_w_s_per_m·v + loss_force_w_per_n2·F²`` while moving.
    ``"thesis"`` (Moniot 2017, Eq. 2-22, the baseline): the conditional powertrain
    coefficient, ``η_accel`` / ``η_decel`` / ``η_cruise(v) = cruise_intercept +
    cruise_slope_per_mps·v`` (clipped to ``[cruise_min, cruise_max]``) by the sign of the
    acceleration beyond ``accel_deadband_mps2``. Either form's coefficients may be
    absent (NaN) when the other is the vehicle's; :meth:`as_form` switches form.
    """

    form: str = "thesis"
    eta_accel: float = math.nan
    eta_decel: float = math.nan
    cruise_intercept: float = math.nan
    cruise_slope_per_mps: float = math.nan
    cruise_min: float = 0.05
    cruise_max: float = 0.98
    accel_deadband_mps2: float = 0.05
    eta_propel: float = math.nan
    eta_regen: float = math.nan
    loss_const_w: float = math.nan
    loss_speed_w_s_per_m: float = math.nan
    loss_force_w_per_n2: float = math.nan
    regen_max_power_w: float = math.inf

    def __post_init__(self) -> None:
        if self.form not in PREDICTIVE_FORMS:
            msg = f"predictive.form must be one of {', '.join(PREDICTIVE_FORMS)}, got {self.form!r}"
            raise ValueError(msg)
        for key in self.coefficients(self.form):
            value = getattr(self, key)
            if math.isnan(value):
                msg = f"predictive.form {self.form!r} needs predictive.{key}"
                raise ValueError(msg)
        # The bounds that keep every closed loop's predictive energy at least its road load
        # (docs/model.md §5): propulsion charged at >= 1x, regeneration credited at <= 1x,
        # losses >= 0.
        for key in ("eta_accel", "eta_decel", "eta_propel", "eta_regen"):
            value = getattr(self, key)
            if not math.isnan(value) and not 0.0 < value <= 1.0:
                msg = f"predictive.{key} must be within (0, 1], got {value}"
                raise ValueError(msg)
        for key in ("loss_const_w", "loss_speed_w_s_per_m", "loss_force_w_per_n2"):
            value = getattr(self, key)
            if not math.isnan(value) and value < 0.0:
                msg = f"predictive.{key} must be >= 0, got {value}"
                raise ValueError(msg)
        if not self.regen_max_power_w >= 0.0:
            msg = f"predictive.regen_max_power_w must be >= 0, got {self.regen_max_power_w}"
            raise ValueError(msg)

    @staticmethod
    def coefficients(form: str) -> tuple[str, ...]:
        """The coefficients a form needs (field names)."""
        if form == "loss":
            return ("eta_propel", "eta_regen", "loss_const_w", "loss_speed_w_s_per_m",
                    "loss_force_w_per_n2")  # fmt: skip
        return ("eta_accel", "eta_decel", "cruise_intercept", "cruise_slope_per_mps")

    def as_form(self, form: str) -> Predictive:
        """The same coefficients read in ``form`` (ValueError if that form's are missing)."""
        return dataclasses.replace(self, form=form)


@dataclass(frozen=True)
class Vehicle:
    name: str
    description: str
    glider: Glider
    final_drive_ratio: float
    final_drive_form: str  # "torque_fraction" or "efficiency"
    final_drive_value: float
    motor: Motor
    battery: Battery
    accessory_w: float
    regen_min_speed_mps: float
    regen_max_power_w: float
    predictive: Predictive
    charging: Charging | None = None
    """AC/DC charging curves and connectors (None: the file gives none)."""
    regen_fraction: float = 1.0
    """Share of the motor-side braking the motor takes above the minimum speed (the friction
    brakes take the rest); 1 unless a vehicle file gives ``regen.fraction``."""
    parameters: dict[str, Any] = field(repr=False, compare=False, default_factory=dict)

    @property
    def final_drive_loss_torque_nm(self) -> float:
        """Final-drive torque loss at the motor side (thesis Eq. 2-7), N·m (0 if efficiency)."""
        if self.final_drive_form == "torque_fraction":
            return self.final_drive_value * self.motor.max_torque_nm
        return 0.0


def with_predictive_form(vehicle: Vehicle, form: str) -> Vehicle:
    """``vehicle`` with its predictive energy read in ``form`` (``"thesis"``: the baseline).

    The copy is named ``"<name>:<form>"`` when the form differs from the file's, so that
    caches keyed by vehicle name (the router's weight sets) keep the two apart.
    """
    if form == vehicle.predictive.form:
        return vehicle
    base = vehicle.name.split(":", 1)[0]
    name = (
        base if form == vehicle.parameters.get("predictive", {}).get("form") else f"{base}:{form}"
    )
    return dataclasses.replace(vehicle, name=name, predictive=vehicle.predictive.as_form(form))


# --------------------------------------------------------------------------- loading
_UNIT_ALIASES = {"-": "1", "": "1", "dimensionless": "1"}


def _num(node: Any, path: str, unit: str) -> float:
    if not isinstance(node, dict) or "value" not in node:
        msg = f"{path}: expected a mapping with value/unit/source, got {node!r}"
        raise ValueError(msg)
    got = _UNIT_ALIASES.get(str(node.get("unit", "")), str(node.get("unit", "")))
    want = _UNIT_ALIASES.get(unit, unit)
    if got != want:
        msg = f"{path}: unit {node.get('unit')!r}, expected {unit!r}"
        raise ValueError(msg)
    if "source" not in node:
        msg = f"{path}: every number needs a source"
        raise ValueError(msg)
    value = node["value"]
    if isinstance(value, list):
        msg = f"{path}: expected a number, got a list"
        raise ValueError(msg)
    return float(value)


def _arr(node: Any, path: str, unit: str) -> tuple[float, ...]:
    if not isinstance(node, dict) or not isinstance(node.get("value"), list):
        msg = f"{path}: expected a mapping whose value is a list"
        raise ValueError(msg)
    got = _UNIT_ALIASES.get(str(node.get("unit", "")), str(node.get("unit", "")))
    if got != _UNIT_ALIASES.get(unit, unit) or "source" not in node:
        msg = f"{path}: unit must be {unit!r} and a source is required"
        raise ValueError(msg)
    return tuple(float(x) for x in node["value"])


def _glider(d: dict) -> Glider:
    mass = _num(d["mass_kg"], "glider.mass_kg", "kg")
    if "inertial_mass_kg" in d:
        mi = _num(d["inertial_mass_kg"], "glider.inertial_mass_kg", "kg")
    else:
        mi = mass * _num(d["inertial_mass_factor"], "glider.inertial_mass_factor", "1")
    r = _num(d["wheel_radius_m"], "glider.wheel_radius_m", "m")
    form = d.get("road_load", "physical")
    if form == "physical":
        rho = _num(d["air_density_kgpm3"], "glider.air_density_kgpm3", "kg/m3")
        cd = _num(d["drag_coef"], "glider.drag_coef", "1")
        area = _num(d["frontal_area_m2"], "glider.frontal_area_m2", "m2")
        c0 = _num(d["rolling_c0"], "glider.rolling_c0", "1")
        c1 = _num(
            d.get("rolling_c1_s_per_m", {"value": 0, "unit": "s/m", "source": "-"}),
            "glider.rolling_c1_s_per_m",
            "s/m",
        )
        return Glider(
            mass, mi, r, mass * G_MPS2 * c0, mass * G_MPS2 * c1, 0.5 * rho * cd * area, form
        )
    if form == "coastdown":
        a = _num(d["coastdown_a_n"], "glider.coastdown_a_n", "N")
        b = _num(d["coastdown_b_n_per_mps"], "glider.coastdown_b_n_per_mps", "N s/m")
        c = _num(d["coastdown_c_n_per_mps2"], "glider.coastdown_c_n_per_mps2", "N s2/m2")
        return Glider(mass, mi, r, a, b, c, form)
    msg = f"glider.road_load must be 'physical' or 'coastdown', got {form!r}"
    raise ValueError(msg)


def _motor(d: dict) -> Motor:
    t_max = _num(d["max_torque_nm"], "motor.max_torque_nm", "N m")
    p_max = _num(d["max_power_w"], "motor.max_power_w", "W")
    losses = d["losses"]
    form = losses["form"]
    if form == "coefficients":
        return Motor(
            t_max,
            p_max,
            form,
            kc_w_per_nm2=_num(losses["kc"], "motor.losses.kc", "W/(N m)2"),
            ki_w_s=_num(losses["ki"], "motor.losses.ki", "W s"),
            kw_w_s3=_num(losses["kw"], "motor.losses.kw", "W s3"),
            const_w=_num(losses["const"], "motor.losses.const", "W"),
        )
    if form == "scaled":
        ref = load_vehicle(losses["reference"]).motor
        if ref.loss_form != "coefficients":
            msg = "motor.losses.reference must use loss coefficients"
            raise ValueError(msg)
        # Thesis Eq. 2-12 ([2.21]): losses at the same normalized operating point
        # (T/T_max, ω/ω_base) scale with rated power.
        scale = p_max / ref.max_power_w
        t_ratio = ref.max_torque_nm / t_max
        w_ratio = ref.base_speed_radps / (p_max / t_max)
        return Motor(
            t_max,
            p_max,
            "coefficients",
            kc_w_per_nm2=ref.kc_w_per_nm2 * t_ratio**2 * scale,
            ki_w_s=ref.ki_w_s * w_ratio * scale,
            kw_w_s3=ref.kw_w_s3 * w_ratio**3 * scale,
            const_w=ref.const_w * scale,
        )
    if form == "efficiency_table":
        frac = _arr(losses["output_power_frac"], "motor.losses.output_power_frac", "1")
        eff = _arr(losses["efficiency"], "motor.losses.efficiency", "1")
        if len(frac) != len(eff) or len(frac) < 2 or np.any(np.diff(frac) <= 0):
            msg = "motor.losses: output_power_frac must increase and match efficiency in length"
            raise ValueError(msg)
        return Motor(t_max, p_max, form, eff_power_frac=frac, eff_values=eff)
    msg = f"motor.losses.form must be coefficients, scaled or efficiency_table, got {form!r}"
    raise ValueError(msg)


def _curve(d: Any, path: str) -> ChargeCurve:
    if not isinstance(d, dict) or "soc_pct" not in d or "power_kw" not in d:
        msg = f"{path}: expected soc_pct and power_kw lists"
        raise ValueError(msg)
    soc = _arr(d["soc_pct"], f"{path}.soc_pct", "%")
    kw = _arr(d["power_kw"], f"{path}.power_kw", "kW")
    try:
        return ChargeCurve(soc, tuple(1000.0 * x for x in kw))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc


def _charging(d: Any) -> Charging | None:
    """The ``charging`` block (None if the file has none)."""
    if d is None:
        return None
    conn = d.get("connectors") if isinstance(d, dict) else None
    if (
        not isinstance(conn, dict)
        or not isinstance(conn.get("value"), list)
        or not conn.get("source")
    ):
        msg = "charging.connectors: expected a mapping with a list value and a source"
        raise ValueError(msg)
    return Charging(_curve(d.get("ac"), "charging.ac"), _curve(d.get("dc"), "charging.dc"),
                    tuple(str(c) for c in conn["value"]))  # fmt: skip


def _battery(d: dict, charging: Charging | None) -> Battery:
    cap = _num(d["capacity_wh"], "battery.capacity_wh", "Wh") * 3600.0
    usable = cap
    if "usable_capacity_wh" in d:
        usable = _num(d["usable_capacity_wh"], "battery.usable_capacity_wh", "Wh") * 3600.0
        if not 0.0 < usable <= cap:
            msg = f"battery.usable_capacity_wh must be in (0, capacity_wh], got {usable / 3600}"
            raise ValueError(msg)
    # The charge-power limit against SoC: the DC curve's shape (what the pack accepts as it
    # fills; a DC charger follows the pack's limit), scaled to max_charge_w.
    limit = {}
    if charging is not None:
        dc = charging.dc
        limit = {"charge_limit_soc_pct": dc.soc_pct,
                 "charge_limit_share": tuple(p / dc.peak_w for p in dc.power_w)}  # fmt: skip
    common = {
        "max_discharge_w": _num(d["max_discharge_w"], "battery.max_discharge_w", "W"),
        "max_charge_w": _num(d["max_charge_w"], "battery.max_charge_w", "W"),
        "soc_start": _num(d["soc_start"], "battery.soc_start", "1"),
        "usable_j": usable,
        **limit,
    }
    form = d.get("form", "resistance")
    if form == "resistance":
        v = _num(d["voltage_v"], "battery.voltage_v", "V")
        kappa = _num(d["resistance_kappa_h"], "battery.resistance_kappa_h", "h")
        # Thesis Eq. 2-14: R = κ·V²/E with E in Wh, so κ is in hours.
        r = kappa * v**2 / (cap / 3600.0)
        return Battery(cap, form, voltage_v=v, resistance_ohm=r, **common)
    if form == "efficiency":
        eff = _num(d["efficiency"], "battery.efficiency", "1")
        return Battery(cap, form, efficiency=eff, **common)
    msg = f"battery.form must be resistance or efficiency, got {form!r}"
    raise ValueError(msg)


_PREDICTIVE_KEYS = {
    # file key: (field, unit)
    "eta_accel": ("eta_accel", "1"),
    "eta_decel": ("eta_decel", "1"),
    "eta_cruise_intercept": ("cruise_intercept", "1"),
    "eta_cruise_slope_per_mps": ("cruise_slope_per_mps", "s/m"),
    "accel_deadband_mps2": ("accel_deadband_mps2", "m/s2"),
    "eta_propel": ("eta_propel", "1"),
    "eta_regen": ("eta_regen", "1"),
    "loss_const_w": ("loss_const_w", "W"),
    "loss_speed_w_s_per_m": ("loss_speed_w_s_per_m", "W s/m"),
    "loss_force_w_per_n2": ("loss_force_w_per_n2", "W/N2"),
    "regen_max_power_w": ("regen_max_power_w", "W"),
}


def _predictive(d: dict) -> Predictive:
    """The ``predictive`` block: its ``form`` (default ``thesis``, the form of files that
    predate the loss form) and whichever coefficients it gives."""
    values = {
        attr: _num(d[key], f"predictive.{key}", unit)
        for key, (attr, unit) in _PREDICTIVE_KEYS.items()
        if key in d
    }
    return Predictive(form=str(d.get("form", "thesis")), **values)


def _regen_fraction(regen: dict) -> float:
    if "fraction" not in regen:
        return 1.0
    frac = _num(regen["fraction"], "regen.fraction", "1")
    if not 0.0 <= frac <= 1.0:
        msg = f"regen.fraction must be within 0..1, got {frac}"
        raise ValueError(msg)
    return frac


def vehicle_from_dict(name: str, data: dict) -> Vehicle:
    """Build a :class:`Vehicle` from the parsed YAML of a vehicle file."""
    fd = data["final_drive"]
    fd_form = fd["loss"]["form"]
    if fd_form == "torque_fraction":
        fd_value = _num(fd["loss"]["fraction"], "final_drive.loss.fraction", "1")
    elif fd_form == "efficiency":
        fd_value = _num(fd["loss"]["efficiency"], "final_drive.loss.efficiency", "1")
    else:
        msg = f"final_drive.loss.form must be torque_fraction or efficiency, got {fd_form!r}"
        raise ValueError(msg)
    regen = data["regen"]
    charging = _charging(data.get("charging"))
    return Vehicle(
        name=name,
        description=str(data.get("description", "")),
        glider=_glider(data["glider"]),
        final_drive_ratio=_num(fd["ratio"], "final_drive.ratio", "1"),
        final_drive_form=fd_form,
        final_drive_value=fd_value,
        motor=_motor(data["motor"]),
        battery=_battery(data["battery"], charging),
        charging=charging,
        accessory_w=_num(data["accessory_w"], "accessory_w", "W"),
        regen_min_speed_mps=_num(regen["min_speed_mps"], "regen.min_speed_mps", "m/s"),
        regen_max_power_w=_num(regen["max_power_w"], "regen.max_power_w", "W"),
        regen_fraction=_regen_fraction(regen),
        predictive=_predictive(data["predictive"]),
        parameters=data,
    )


def list_vehicles() -> list[str]:
    """Names of the vehicles in the catalogue (the YAML file stems), sorted."""
    return sorted(p.stem for p in VEHICLES_DIR.glob("*.yaml"))


@functools.cache
def load_vehicle(name: str) -> Vehicle:
    """Load a catalogue vehicle by name (``"leaf-2013"``); raises :class:`UnknownVehicleError`."""
    names = list_vehicles()
    if name not in names:
        raise UnknownVehicleError(name, names)
    with (VEHICLES_DIR / f"{name}.yaml").open(encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    return vehicle_from_dict(name, data)

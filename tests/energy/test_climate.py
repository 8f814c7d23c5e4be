"""Payload and climate (``app/energy/climate.py``) in the energy models and on routes.

Expected numbers and their sources:

* the road load (docs/model.md §2): ``F = m·g·cosβ·(c0 + c1·v) + ½·ρ·Cd·A·v² + m·g·sinβ +
  m_i·a``: on the same profile a payload p scales the rolling and grade energies by
  (m + p)/m and the inertial one by (m_i + p)/m_i, and leaves the drag alone;
* the Leaf file's hvac block: a 120 W/K cabin below its 18 °C balance point, a heat pump
  of COP 1.8 and a 150 W blower: at −10 °C, 120 × 28 / 1.8 + 150 = 2016.7 W on top of its
  300 W accessory; at 20 °C, between the balance points, nothing;
* the README's trip (Sant Julià de Lòria to Encamp, ~4 kWh for the Leaf): from 30 % of
  24 kWh it arrives with ~13 %, above the 10 % reserve; with 400 kg aboard at −10 °C it
  takes ~5.4 kWh and arrives below it.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import evaluate, load_vehicle
from app.energy.climate import hvac_of, with_conditions
from app.profile import SpeedProfile

LEAF = load_vehicle("leaf-2013")
TRIP = {"origin": {"lat": 42.4636, "lon": 1.4913}, "destination": {"lat": 42.5440, "lon": 1.5960}}


def _hill_profile() -> SpeedProfile:
    t = np.arange(0.0, 200.0, 0.1)
    v = np.minimum(np.minimum(t, 20.0), np.maximum(200.0 - t, 0.0))
    a = np.gradient(v, t)
    x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.1)))
    return SpeedProfile(t_s=t, x_m=x, v_mps=v, a_mps2=a, grade=np.full(t.size, 0.04))


def test_a_payload_scales_the_mass_terms_of_the_road_load():
    prof = _hill_profile()
    base, loaded = evaluate(prof, LEAF), evaluate(prof, with_conditions(LEAF, payload_kg=400))
    m, mi = LEAF.glider.mass_kg, LEAF.glider.inertial_mass_kg
    b, ld = base.tractive, loaded.tractive
    assert ld.grade_j / b.grade_j == pytest.approx((m + 400) / m, rel=1e-12)
    assert ld.rolling_j / b.rolling_j == pytest.approx((m + 400) / m, rel=1e-12)
    assert ld.inertia_j / b.inertia_j == pytest.approx((mi + 400) / mi, rel=1e-9)
    assert ld.drag_j == pytest.approx(b.drag_j, rel=1e-12)


def test_the_cabin_load_at_the_leafs_balance_points():
    hvac = hvac_of(LEAF)
    assert hvac.power_w(-10.0) == pytest.approx(120 * 28 / 1.8 + 150)
    assert hvac.power_w(20.0) == 0.0
    cold = with_conditions(LEAF, ambient_c=-10.0)
    assert cold.accessory_w == pytest.approx(300 + 2016.6667, rel=1e-6)
    assert cold.name == "leaf-2013@-10C"
    assert with_conditions(LEAF, payload_kg=304).name == "leaf-2013+300kg"  # to 10 kg
    with pytest.raises(ValueError, match="payload_kg"):
        with_conditions(LEAF, payload_kg=-5)


def test_cold_adds_its_power_over_the_trip(andorra_client):
    body = {**TRIP, "k": 1, "signals": "red", "vehicle_limits": False}
    (warm,) = andorra_client.post("/route", json=body).json()["routes"]
    same_path = {"edges": warm["edges"], "start_offset_m": warm["start_offset_m"],
                 "end_offset_m": warm["end_offset_m"], "signals": "red",
                 "vehicle_limits": False}  # fmt: skip
    cold = andorra_client.post("/route/evaluate", json={**same_path, "ambient_c": -10}).json()
    assert cold["conditions"] == {"payload_kg": 0.0, "ambient_c": -10.0, "accessory_w": 2316.7}
    extra_kwh = 2016.6667 * warm["ttt_s"] / 3.6e6  # the same profile: only the accessory
    assert cold["energy_kwh"] - warm["energy_kwh"] == pytest.approx(extra_kwh, abs=2e-3)
    assert cold["energy_full_kwh"] - warm["energy_full_kwh"] == pytest.approx(extra_kwh, abs=2e-3)


def test_payload_and_cold_change_the_reachability(andorra_client):
    body = {**TRIP, "k": 3, "soc_start_pct": 30}
    easy = andorra_client.post("/route", json=body).json()
    hard = andorra_client.post("/route", json={**body, "payload_kg": 400, "ambient_c": -10}).json()
    assert all(r["reachable"] for r in easy["routes"])
    assert not any(r["reachable"] for r in hard["routes"])
    assert hard["routes"][0]["energy_kwh"] > easy["routes"][0]["energy_kwh"] + 1.0
    assert easy["vehicle"] == hard["vehicle"] == "leaf-2013" and "conditions" not in easy


@pytest.mark.parametrize(
    ("extra", "field"),
    [({"payload_kg": -1}, "payload_kg"), ({"payload_kg": 1e9}, "payload_kg"),
     ({"ambient_c": 99}, "ambient_c"), ({"ambient_c": "NaN"}, "ambient_c")],
)  # fmt: skip
def test_bad_payload_or_climate_is_a_422_naming_the_field(andorra_client, extra, field):
    r = andorra_client.post("/route", json={**TRIP, **extra})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", field]

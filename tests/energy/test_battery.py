"""The state of charge along a drive (``app/energy/battery.py``) and the battery data.

Expected numbers and their sources:

* a constant draw P for a time t from an efficiency battery (the Zoe's FASTSim
  constant 0.98489) takes P·t/η from its 51.984 kWh usable window (FASTSim's
  (0.98 − 0.029) × 54.66 kWh): 10 kW for an hour from 80 % leaves 60.468 %;
* a resistance battery's SoC falls by the powertrain's own internal energy (V·I, thesis
  Eq. 2-14…2-19, the ``internal_j`` of :func:`app.energy.evaluate`) over the usable
  capacity, where nothing is clipped;
* the charge-power limit is the DC curve's shape times ``max_charge_w``: the Leaf's DC
  curve is 10 kW at 90 % and 2 kW at 100 % of a 45 kW peak, so at 95 % it accepts
  6/45 × 80 kW = 10.67 kW and a 50 kW regeneration loses the other 39.33 kW;
* a full battery takes nothing: the SoC stays at 100 % and the regeneration is lost.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from app.energy import evaluate, load_vehicle, vehicle_from_dict
from app.energy.battery import soc_along
from app.energy.vehicle import VEHICLES_DIR
from app.profile import SpeedProfile


def test_constant_draw_from_an_efficiency_battery():
    zoe = load_vehicle("zoe-2022")
    trace = soc_along(np.full(3600, 10_000.0), np.ones(3600), zoe, 80.0)
    expected = 80.0 - 100.0 * 10.0 / 0.9848857801796105 / 51.984
    assert trace.arrival_pct == pytest.approx(expected, abs=1e-9)  # 60.468 %
    assert trace.regen_lost_j == 0.0
    # One long step is split: the same figure.
    one = soc_along(np.array([10_000.0]), np.array([3600.0]), zoe, 80.0)
    assert one.arrival_pct == pytest.approx(expected, abs=1e-9)


def test_a_resistance_battery_follows_the_powertrains_internal_energy():
    leaf = load_vehicle("leaf-2013")
    t = np.arange(0.0, 120.0, 0.1)
    v = np.minimum(t, 15.0)  # 1 m/s² to 54 km/h, then cruise: no regeneration
    a = np.where(t < 15.0, 1.0, 0.0)
    x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.1)))
    result = evaluate(SpeedProfile(t_s=t, x_m=x, v_mps=v, a_mps2=a, grade=np.full(t.size, 0.03)),
                      leaf)  # fmt: skip
    drop_pct = 100.0 * result.internal_j / leaf.battery.usable_j
    assert (result.soc[0] - result.soc[-1]) * 100.0 == pytest.approx(drop_pct, rel=1e-9)


def test_the_charge_limit_near_full_caps_regeneration():
    leaf = load_vehicle("leaf-2013")
    trace = soc_along(np.full(10, -50_000.0), np.ones(10), leaf, 95.0)
    accepted_w = 6.0 / 45.0 * 80_000.0
    # 10.67 kW for 10 s is 0.12 % of 24 kWh (a little less through the pack's resistance);
    # as the SoC rises the limit falls a little, so slightly more is lost.
    assert trace.regen_lost_j == pytest.approx((50_000.0 - accepted_w) * 10.0, rel=2e-3)
    assert 95.11 < trace.arrival_pct < 95.1235


def test_a_full_battery_takes_nothing():
    zoe = load_vehicle("zoe-2022")
    trace = soc_along(np.full(100, -20_000.0), np.ones(100), zoe, 100.0)
    assert trace.arrival_pct == 100.0 and trace.soc_pct.max() == 100.0
    # At 100 % the Zoe's curve still allows 8.7 % of its limit for a step, which the
    # clip at 100 % then throws away too: all of the 2 MJ is lost.
    assert trace.regen_lost_j == pytest.approx(2.0e6, rel=1e-9)
    below = soc_along(np.full(100, -20_000.0), np.ones(100), zoe, 50.0)
    assert below.regen_lost_j == 0.0 and below.arrival_pct > 50.0


def test_every_catalogue_vehicle_has_its_battery_and_charging():
    published = {  # usable kWh, AC kW, DC peak kW, connectors (the files' cited figures)
        "leaf-2013": (24.0, 6.6, 45.0, ("type1", "chademo")),
        "zoe-2022": (51.984, 22.0, 46.0, ("type2", "type2_combo")),
        "bolt-2017": (60.0, 7.2, 55.0, ("type1", "type1_combo")),
    }
    for name, (usable, ac, dc, connectors) in published.items():
        v = load_vehicle(name)
        assert v.battery.usable_j / 3.6e6 == pytest.approx(usable)
        assert v.charging.ac.peak_w == pytest.approx(ac * 1000)
        assert v.charging.dc.peak_w == pytest.approx(dc * 1000)
        assert v.charging.connectors == connectors
        assert v.battery.charge_limit_share[-1] < 0.1  # nearly nothing is accepted at full


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        (lambda d: d["charging"]["dc"]["soc_pct"].update(value=[0.0, 50.0]), "as many powers"),
        (
            lambda d: d["charging"]["dc"]["soc_pct"].update(value=[10.0 * i for i in range(1, 10)]),
            "rise from 0 to 100",
        ),
        (lambda d: d["charging"]["ac"]["power_kw"].update(value=[6.6, -1.0, 1.5]), ">= 0"),
        (lambda d: d["charging"]["connectors"].pop("source"), "connectors"),
        (lambda d: d["battery"]["usable_capacity_wh"].update(value=30000.0), "usable_capacity"),
    ],
)
def test_bad_battery_data_is_refused_naming_the_field(change, needle):
    data = yaml.safe_load((VEHICLES_DIR / "leaf-2013.yaml").read_text(encoding="utf-8"))
    data = copy.deepcopy(data)
    change(data)
    with pytest.raises(ValueError, match=needle):
        vehicle_from_dict("bad", data)

"""The state of charge on ``POST /route``, ``/route/evaluate`` and ``/route/profiles``.

Expected facts and their sources:

* without ``soc_start_pct`` nothing changes: no battery field in the answer;
* the Zoe's battery is a constant efficiency (FASTSim's 0.98489 over a 51.984 kWh usable
  window), so from mid-range, where nothing is clipped, the SoC falls by the full model's
  terminal energy over them: ``Δ% = 100·E/(η·51.984 kWh)`` for a route that only draws,
  to the rounding of the net energy's regenerating part (η on a charge, 1/η on a draw);
* Andorra la Vella (about 1,020 m) to the Encamp hillside (about 1,400 m) climbs ~380 m;
  the other way descends it: from 100 % the battery can store none of that descent's
  regeneration (``regen_lost_kwh`` > 0, arrival ≤ 100 %), from 50 % it stores it all;
* a route whose SoC falls below the reserve is returned with ``reachable: false`` and a
  message that says where, and ranks after every reachable one;
* a reserve above the start SoC, or a SoC outside 0–100 or NaN, is a 422 naming the field.
"""

from __future__ import annotations

import pytest

from app.routing.router import EvaluatedRoute, RouteBattery, select_routes

UP = {
    "origin": {"lat": 42.5063, "lon": 1.5218},
    "destination": {"lat": 42.5440, "lon": 1.5960},
    "signals": "red",
    "k": 3,
}
DOWN = {**UP, "origin": UP["destination"], "destination": UP["origin"]}
BATTERY_FIELDS = ("soc_arrival_pct", "soc_min_pct", "reachable", "regen_lost_kwh")


def _routes(andorra_client, body):
    r = andorra_client.post("/route", json=body)
    assert r.status_code == 200, r.text
    return r.json()["routes"]


def test_without_a_start_soc_nothing_changes(andorra_client):
    for route in _routes(andorra_client, UP):
        assert not set(BATTERY_FIELDS) & set(route)


def test_the_soc_falls_by_the_full_models_energy(andorra_client):
    routes = _routes(andorra_client, {**UP, "vehicle": "zoe-2022", "soc_start_pct": 60})
    plain = _routes(andorra_client, {**UP, "vehicle": "zoe-2022"})
    assert [r["nodes"] for r in routes] == [r["nodes"] for r in plain]  # the same routes
    for r in routes:
        drop = 100.0 * r["energy_full_kwh"] / (0.9848857801796105 * 51.984)
        assert r["soc_arrival_pct"] == pytest.approx(60.0 - drop, abs=0.05)
        assert r["soc_min_pct"] <= r["soc_arrival_pct"] + 1e-9
        assert r["reachable"] is True and r["regen_lost_kwh"] == 0.0


def test_a_full_battery_descending_loses_regeneration(andorra_client):
    full = _routes(andorra_client, {**DOWN, "soc_start_pct": 100})
    half = _routes(andorra_client, {**DOWN, "soc_start_pct": 50})
    for f, h in zip(full, half, strict=True):
        assert f["energy_full_kwh"] < 0  # the descent regenerates more than it draws
        assert f["soc_arrival_pct"] <= 100.0 and f["regen_lost_kwh"] > 0.1
        assert h["regen_lost_kwh"] == 0.0 and h["soc_arrival_pct"] > 50.0
        # What the full battery could not store is what it arrives short of the half one's gain.
        assert f["soc_arrival_pct"] < 100.0 + (h["soc_arrival_pct"] - 50.0)


def test_a_route_below_the_reserve_is_unreachable_and_says_where(andorra_client):
    routes = _routes(andorra_client, {**UP, "soc_start_pct": 12, "soc_reserve_pct": 5})
    # The Leaf's 24 kWh: the climb takes ~2 kWh, ~8.5 % of it.
    for r in routes:
        assert r["reachable"] is False and r["soc_min_pct"] < 5
        assert "below the 5 % reserve" in r["message"] and " km in" in r["message"]
    ok = _routes(andorra_client, {**UP, "soc_start_pct": 30, "soc_reserve_pct": 5})
    assert all(r["reachable"] and r["message"] == "" for r in ok)


def _route(energy_j: float, reachable: bool) -> EvaluatedRoute:
    battery = RouteBattery(50.0, 10.0, 20.0 if reachable else 5.0, 20.0 if reachable else 5.0,
                           reachable, 0.0)  # fmt: skip
    return EvaluatedRoute(edges=[0], start_offset_m=0.0, end_offset_m=1.0, energy_j=energy_j,
                          energy_full_j=energy_j, tractive_j=energy_j, ttt_s=100.0,
                          distance_m=1.0, stops={}, battery=battery)  # fmt: skip


def test_reachable_routes_rank_before_unreachable_ones():
    cheap_unreachable, dear_reachable = _route(1.0e6, False), _route(2.0e6, True)
    chosen = select_routes([cheap_unreachable, dear_reachable], 2)
    assert chosen == [dear_reachable, cheap_unreachable]


def test_the_profile_and_the_chart_carry_the_soc(andorra_client):
    body = {**UP, "k": 1, "soc_start_pct": 80}
    (route,) = andorra_client.post("/route", json={**body, "profile": True}).json()["routes"]
    soc = route["profile"]["soc_pct"]
    assert len(soc) == len(route["profile"]["x_m"]) and soc[0] == 80.0
    assert soc[-1] == pytest.approx(route["soc_arrival_pct"], abs=0.02)
    (series,) = andorra_client.post("/route/profiles", json=body).json()["routes"]
    assert series["soc_pct"][0] == 80.0 and series["soc_reserve_pct"] == 10.0
    assert series["soc_pct"][-1] == pytest.approx(route["soc_arrival_pct"], abs=0.02)


def test_evaluate_gives_the_same_battery_figures(andorra_client):
    (route,) = _routes(andorra_client, {**UP, "k": 1, "soc_start_pct": 70})
    ev = andorra_client.post("/route/evaluate", json={
        "edges": route["edges"], "start_offset_m": route["start_offset_m"],
        "end_offset_m": route["end_offset_m"], "signals": "red", "soc_start_pct": 70,
    })  # fmt: skip
    assert ev.status_code == 200, ev.text
    for key in BATTERY_FIELDS:
        assert ev.json()[key] == pytest.approx(route[key], abs=0.011)


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"soc_start_pct": 120}, "soc_start_pct"),
        ({"soc_start_pct": -1}, "soc_start_pct"),
        ({"soc_start_pct": "NaN"}, "soc_start_pct"),
        ({"soc_start_pct": 8, "soc_reserve_pct": 10}, "soc_reserve_pct"),
        ({"soc_start_pct": 50, "soc_reserve_pct": 101}, "soc_reserve_pct"),
    ],
)
def test_bad_battery_input_is_a_422_naming_the_field(andorra_client, extra, field):
    for path in ("/route", "/route/profiles"):
        r = andorra_client.post(path, json={**UP, **extra})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"] == ["body", field]

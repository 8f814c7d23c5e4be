"""Answers that explain themselves (issue 21, item 2), on the README's trip (Sant Julià
de Lòria to Encamp, Andorra 2021).

* the reference fastest route is always named: its rank when returned, else (k = 1) its
  figures, and ``eco_saving_pct`` is measured against exactly those figures, relative to
  max(|fastest|, 0.1 kWh) (``SAVING_FLOOR_J``);
* with k = 10 the answer says why only three came back;
* ``eco_fastest_edges_apart`` counts the road edges one drives and the other does not
  (0 when the eco route is the fastest).
"""

from __future__ import annotations

import pytest

TRIP = {"origin": {"lat": 42.4636, "lon": 1.4913}, "destination": {"lat": 42.5440, "lon": 1.5960}}


def test_the_reference_fastest_is_named_whatever_k(andorra_client):
    one = andorra_client.post("/route", json={**TRIP, "k": 1}).json()
    three = andorra_client.post("/route", json={**TRIP, "k": 3}).json()
    f1, f3 = one["fastest"], three["fastest"]
    assert f1["rank"] is None and len(one["routes"]) == 1  # not returned with k = 1
    fast = three["routes"][f3["rank"] - 1]
    assert fast["fastest"] and f3["ttt_s"] == fast["ttt_s"]
    assert f3["energy_kwh"] == fast["energy_kwh"] and f3["distance_m"] == fast["distance_m"]
    for answer in (one, three):
        eco = next(r for r in answer["routes"] if r["eco"])
        f = answer["fastest"]
        saving = 100 * (f["energy_kwh"] - eco["energy_kwh"]) / max(abs(f["energy_kwh"]), 0.1)
        assert answer["eco_saving_pct"] == pytest.approx(saving, abs=0.03)  # kWh to 3 decimals
        assert answer["eco_fastest_edges_apart"] > 0 and "omitted" not in answer


def test_fewer_routes_than_asked_say_why(andorra_client):
    ten = andorra_client.post("/route", json={**TRIP, "k": 10}).json()
    om = ten["omitted"]
    assert om["requested"] == 10 and om["returned"] == len(ten["routes"]) < 10
    assert om["candidates"] >= om["returned"] + om["shared_over_80_pct"]
    assert "no further path" in om["reason"]
    if om["shared_over_80_pct"]:
        assert "over 80 %" in om["reason"]


def test_an_eco_route_that_is_the_fastest_is_zero_edges_apart(andorra_client):
    # Two points of Andorra la Vella ~700 m apart (seeded pairs_in_band, seed 11): the
    # least-energy route is the least-time one.
    body = {"origin": {"lat": 42.508905, "lon": 1.521610},
            "destination": {"lat": 42.510481, "lon": 1.529649}, "k": 3}  # fmt: skip
    answer = andorra_client.post("/route", json=body).json()
    eco = next(r for r in answer["routes"] if r["eco"])
    assert eco["fastest"] and answer["fastest"]["rank"] == eco["rank"]
    assert answer["eco_fastest_edges_apart"] == 0 and answer["eco_fastest_shared_pct"] == 100.0

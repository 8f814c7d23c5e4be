"""Charging stations and charging plans (app/graph/stations.py, app/routing/charging.py).

Expected facts and their sources:

* OSM's ``amenity=charging_station`` scheme: ``socket:<type>=<count>`` and
  ``socket:<type>:output=<power>``; "3.7 kW;22 kW" is two outputs, 22 kW the largest;
* a charging stop's time is the charging curve's integral (SoCs shown to 0.01 %, so
  its energy agrees to 0.011 kWh), ``∫ E_usable dSoC / P(SoC)``
  with ``P = min(station power, the vehicle's DC curve)`` (the Zoe file's curve:
  46 kW from 10 to 40 %, 33 kW at 70 %), plus the 120 s stop overhead; the energy into the
  battery is ``E_usable · ΔSoC`` (51.984 kWh for the Zoe);
* on the big region's cut, from 8 % with a 5 % reserve the Zoe cannot drive 15–60 km
  trips (~0.15 kWh/km, ~2.8 % of its battery per 10 km); the plan's legs, each evaluated
  again through ``/route/evaluate`` from the SoC the plan says it departs with, arrive
  with the SoC the plan says and never fall below the reserve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.energy import load_vehicle
from app.graph.stations import (
    Station,
    StationFileError,
    parse_power_kw,
    read_station_file,
    station_from_tags,
)
from app.main import create_app
from app.routing.charging import STOP_OVERHEAD_S, charger_for
from app.settings import Settings
from benchmarks.bench_route import pairs_in_band

ZOE = load_vehicle("zoe-2022")


def test_osm_socket_tags():
    st = station_from_tags("node/1", 42.5, 1.5, {
        "amenity": "charging_station", "name": "Plaça", "capacity": "4",
        "socket:type2": "2", "socket:type2:output": "3.7 kW;22 kW",
        "socket:chademo": "1", "socket:chademo:output": "50 kW", "socket:schuko": "no",
    })  # fmt: skip
    assert st.sockets == {"type2": 22.0, "chademo": 50.0} and st.capacity == 4
    assert parse_power_kw("50000 W") == 50.0 and parse_power_kw("11kW") == 11.0
    assert math.isnan(parse_power_kw("fast"))


def test_a_stops_time_is_the_curves_integral():
    st = Station("x", "", 0.0, 0.0, {"type2_combo": 50.0, "type2": 43.0})
    ch = charger_for(ZOE, st)
    assert ch.connector == "type2_combo" and ch.station_w == 50_000.0
    soc = np.linspace(10.0, 80.0, 70_001)
    power_w = np.minimum(ZOE.charging.dc.power_at_w(soc), 50_000.0)
    direct_s = np.trapezoid(ZOE.battery.usable_j / 100.0 / power_w, soc)
    assert ch.seconds(10.0, 80.0) == pytest.approx(direct_s, rel=2e-3)  # ~49 min
    leaf_only_ac = Station("y", "", 0.0, 0.0, {"type2": 22.0})
    assert charger_for(load_vehicle("leaf-2013"), leaf_only_ac) is None  # Type 1 and CHAdeMO


def test_station_files_name_the_bad_row_and_field(tmp_path):
    good = tmp_path / "s.csv"
    good.write_text("id,lat,lon,connectors,power_kw\na,42.5,1.5,type2_combo:50;type2,22\n")
    (st,) = read_station_file(good)
    assert st.sockets == {"type2_combo": 50.0, "type2": 22.0}
    bad_rows = [
        ("a,x,1.5,type2,22", "lat"),
        ("a,42.5,1.5,,22", "connectors"),
        ("a,42.5,1.5,type2,0", "power_kw"),
        ("a,42.5,1.5,type2:abc,", "connectors"),
    ]
    for row, field in bad_rows:
        bad = tmp_path / "bad.csv"
        bad.write_text(f"id,lat,lon,connectors,power_kw\n{row}\n")
        with pytest.raises(StationFileError, match=f"row 1: {field}"):
            read_station_file(bad)
    geo = tmp_path / "s.geojson"
    geo.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature", '
                   '"geometry": {"type": "Point", "coordinates": [1.5, 42.5]}, '
                   '"properties": {"connectors": "chademo:50", "name": "G"}}]}')  # fmt: skip
    (g,) = read_station_file(geo)
    assert (g.lat, g.lon, g.sockets, g.name) == (42.5, 1.5, {"chademo": 50.0}, "G")


@pytest.fixture(scope="module")
def cut_client(big_cut):
    _, region = big_cut
    app = create_app(Settings())
    app.state.regions = {"cut": region}
    with TestClient(app) as c:
        yield c, region


def _leg_check(client, route, stops, body):
    """Each leg of a planned route evaluated again from the SoC it departs with."""
    cuts = [0, *(s["at_edge"] for s in stops), len(route["edges"])]
    socs = [body["soc_start_pct"], *(s["soc_depart_pct"] for s in stops)]
    arrivals = [*(s["soc_arrive_pct"] for s in stops), route["soc_arrival_pct"]]
    for k in range(len(cuts) - 1):
        edges = route["edges"][cuts[k] : cuts[k + 1]]
        leg = {"edges": edges, "soc_start_pct": socs[k], "soc_reserve_pct": 0,
               "vehicle": body["vehicle"], "signals": body["signals"]}  # fmt: skip
        if k == 0:
            leg["start_offset_m"] = route["start_offset_m"]
        if k == len(cuts) - 2:
            leg["end_offset_m"] = route["end_offset_m"]
        ev = client.post("/route/evaluate", json=leg)
        assert ev.status_code == 200, ev.text
        assert ev.json()["soc_arrival_pct"] == pytest.approx(arrivals[k], abs=0.02)
        assert ev.json()["soc_min_pct"] >= body["soc_reserve_pct"] - 0.01


def test_a_plan_gets_there_and_each_stop_holds(cut_client):
    client, region = cut_client
    pairs = pairs_in_band(region, np.random.default_rng(3), 6, band_m=(15_000.0, 60_000.0))
    planned = 0
    for o, d, _ in pairs:
        body = {"origin": {"lat": o[1], "lon": o[0]}, "destination": {"lat": d[1], "lon": d[0]},
                "vehicle": "zoe-2022", "signals": "red", "k": 3, "soc_start_pct": 8,
                "soc_reserve_pct": 5, "charging": "plan"}  # fmt: skip
        r = client.post("/route", json=body)
        assert r.status_code == 200, r.text
        routes = r.json()["routes"]
        direct = [x for x in routes if not x["charging"]]
        assert direct and not any(x["reachable"] for x in direct)  # longer than the charge
        first = routes[0]
        if not first["charging"]:
            assert "no charging plan" in first["message"]
            continue
        planned += 1
        stops = first["charge_stops"]
        assert first["reachable"] and first["soc_min_pct"] >= 5 - 1e-9 and stops
        assert first["trip_s"] == pytest.approx(first["ttt_s"] + first["charge_s"], abs=0.11)
        for s in stops:
            assert s["soc_depart_pct"] > s["soc_arrive_pct"] >= 5 - 0.01
            assert s["energy_kwh"] == pytest.approx(
                51.984 * (s["soc_depart_pct"] - s["soc_arrive_pct"]) / 100, abs=0.011)  # fmt: skip
            st = Station("s", "", 0.0, 0.0, {s["station"]["connector"]: s["station"]["power_kw"]})
            curve_s = charger_for(ZOE, st).seconds(s["soc_arrive_pct"], s["soc_depart_pct"])
            assert s["charge_s"] == pytest.approx(STOP_OVERHEAD_S + curve_s, abs=1.0)
        _leg_check(client, first, stops, body)
    assert planned >= 4


def test_no_station_no_plan_and_the_message_says_why(andorra, monaco):
    for region, why in ((andorra, "connector"), (monaco, "has no charging station")):
        app = create_app(Settings())
        app.state.regions = {region.name: region}
        a, b = 0, region.n_nodes // 2
        lat, lon = region.node_lat, region.node_lon
        body = {"origin": {"lat": float(lat[a]), "lon": float(lon[a])},
                "destination": {"lat": float(lat[b]), "lon": float(lon[b])},
                "soc_start_pct": 0.5, "soc_reserve_pct": 0.5, "charging": "plan",
                "k": 1}  # fmt: skip
        with TestClient(app) as c:
            r = c.post("/route", json=body)
        assert r.status_code == 200, r.text
        (route,) = r.json()["routes"]
        assert route["reachable"] is False and route["charge_stops"] == []
        assert "no charging plan" in route["message"] and why in route["message"]


@pytest.mark.parametrize(
    ("extra", "field"),
    [({"charging": "plan"}, "charging"), ({"charging": "maybe", "soc_start_pct": 5}, "charging"),
     ({"charging": "plan", "soc_start_pct": 5, "soc_reserve_pct": 1,
       "charging_objective": "money"}, "charging_objective")],
)  # fmt: skip
def test_bad_charging_input_is_a_422_naming_the_field(cut_client, extra, field):
    client, region = cut_client
    body = {"origin": {"lat": float(region.node_lat[0]), "lon": float(region.node_lon[0])},
            "destination": {"lat": float(region.node_lat[9]), "lon": float(region.node_lon[9])},
            **extra}  # fmt: skip
    r = client.post("/route", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", field]

"""``steps=true`` and ``annotations`` on ``GET /route/v1`` (issue 22, items 1 and 2):
turn-by-turn steps in OSRM v5's maneuver vocabulary, from the README's trip on the real
Andorra extract.

Expected facts and their sources:

* OSRM's step shape (its HTTP API documentation, "RouteStep" and "StepManeuver"): each
  leg's steps start with ``depart`` and end with ``arrive`` (distance 0); every step has
  ``name``, ``distance``, ``duration``, ``weight``, ``geometry``, ``mode``,
  ``driving_side``, ``intersections`` and a ``maneuver`` with ``type``, ``location``,
  ``bearing_before``, ``bearing_after``; ``roundabout`` maneuvers carry ``exit``; a step's
  geometry starts at its maneuver's location and ends where the next step starts;
* a leg's steps add up to the leg (OSRM's steps partition the leg), so here their
  distances, durations and energies sum to the leg's figures, up to rounding;
* the annotation arrays have one entry per segment of the leg's full geometry;
* the README trip (Sant Julià de Lòria → Encamp) drives the CG-1 up the valley and then
  the CG-2 to Encamp (the two numbered main roads of Andorra, OpenStreetMap ``ref``
  tags), so its summary names them, and a driver meets roundabouts on the way (the
  valley's CG-1/CG-2 junctions are roundabouts in the 2021 extract).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import polyline
import pytest

from app.routing.guidance import bearing_deg, modifier, turn_deg

A = (1.4913, 42.4636)  # Sant Julià de Lòria (lon, lat), the README's trip
B = (1.5960, 42.5440)  # the Encamp hillside
C = (1.5218, 42.5063)  # Andorra la Vella, a via point
TYPES = {"depart", "arrive", "turn", "new name", "continue", "merge", "on ramp", "off ramp",
         "fork", "end of road", "roundabout", "rotary", "roundabout turn", "notification",
         "exit roundabout", "exit rotary", "use lane"}  # fmt: skip
"""OSRM v5's maneuver types (its API documentation)."""
MODIFIERS = {"uturn", "sharp right", "right", "slight right", "straight", "slight left",
             "left", "sharp left"}  # fmt: skip


@pytest.fixture(scope="module")
def trip(andorra_client):
    path = f"/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}"
    params = {"steps": "true", "annotations": "true", "overview": "full",
              "geometries": "polyline6"}  # fmt: skip
    r = andorra_client.get(path, params=params)
    assert r.status_code == 200, r.text
    return r.json()


def test_steps_partition_the_leg(trip):
    route = trip["routes"][0]
    (leg,) = route["legs"]
    steps = leg["steps"]
    assert steps[0]["maneuver"]["type"] == "depart"
    assert steps[-1]["maneuver"]["type"] == "arrive" and steps[-1]["distance"] == 0
    assert len(steps) >= 10  # a 14 km mountain trip through three towns
    n = len(steps)
    assert sum(s["distance"] for s in steps) == pytest.approx(leg["distance"], abs=0.05 * n)
    assert sum(s["duration"] for s in steps) == pytest.approx(leg["duration"], abs=0.05 * n)
    assert sum(s["weight"] for s in steps) == pytest.approx(leg["weight"], abs=1e-3)
    assert all(s["weight"] == s["energy_kwh"] for s in steps)
    line = polyline.decode(route["geometry"], 6)
    joined = [polyline.decode(s["geometry"], 6) for s in steps]
    assert joined[0][0] == line[0] and joined[-2][-1] == line[-1]
    for a, b in itertools.pairwise(joined):
        assert a[-1] == b[0]  # each step ends where the next begins
    for s, g in zip(steps, joined, strict=True):
        m = s["maneuver"]
        assert m["type"] in TYPES and m.get("modifier", "straight") in MODIFIERS
        assert m["location"] == pytest.approx([g[0][1], g[0][0]], abs=1.1e-6)
        assert 0 <= m["bearing_before"] < 360 and 0 <= m["bearing_after"] < 360
        assert s["mode"] == "driving" and s["driving_side"] == "right"
        assert s["intersections"][0]["location"] == m["location"]
        for x in s["intersections"][1:]:  # the junctions passed: on the step's own line
            assert len(x["bearings"]) == len(x["entry"]) >= 3
            assert x["entry"][x["out"]] and 0 <= x["in"] < len(x["bearings"])
            assert min(math.dist(x["location"], (lon, lat)) for lat, lon in g) < 1.5e-6  # 2 x 1e-6
    assert sum(len(s["intersections"]) for s in steps) > 2 * n  # OSRM lists every one


def test_steps_name_the_roads_and_roundabouts(trip):
    leg = trip["routes"][0]["legs"][0]
    assert leg["summary"] == "CG-1, CG-2"
    refs = [s.get("ref", "") for s in leg["steps"]]
    assert "CG-1" in refs and "CG-2" in refs
    assert refs.index("CG-1") < len(refs) - 1 - refs[::-1].index("CG-2")  # CG-1, then CG-2
    rounds = [s["maneuver"] for s in leg["steps"] if s["maneuver"]["type"] == "roundabout"]
    assert rounds and all(m["exit"] >= 1 for m in rounds)
    assert trip["waypoints"][1]["name"] == "CG-2"  # the destination snaps onto the CG-2


def test_depart_bearing_is_the_first_segments(trip):
    leg = trip["routes"][0]["legs"][0]
    (lat1, lon1), (lat2, lon2) = polyline.decode(leg["steps"][0]["geometry"], 6)[:2]
    expected = float(bearing_deg(lon1, lat1, lon2, lat2))
    assert abs(turn_deg(expected, leg["steps"][0]["maneuver"]["bearing_after"])) <= 1.0


def test_annotations_per_segment_sum_to_the_leg(trip):
    route = trip["routes"][0]
    leg = route["legs"][0]
    a = leg["annotation"]
    segments = len(polyline.decode(route["geometry"], 6)) - 1
    assert {k: len(v) for k, v in a.items()} == dict.fromkeys(
        ("distance", "duration", "speed", "weight", "energy"), segments
    )
    assert sum(a["distance"]) == pytest.approx(leg["distance"], abs=0.5)
    assert sum(a["duration"]) == pytest.approx(leg["duration"], abs=0.5)
    assert sum(a["energy"]) == pytest.approx(leg["energy_kwh"], abs=1e-3)
    speed = np.array(a["speed"])
    moving = np.array(a["duration"]) > 0.5
    assert speed.max() <= 90 / 3.6 + 0.1  # Andorra's limits stay at or under 90 km/h
    assert np.allclose(speed[moving], (np.array(a["distance"]) / np.array(a["duration"]))[moving],
                       atol=0.06)  # fmt: skip


def test_annotation_subset_and_bad_names(andorra_client):
    path = f"/route/v1/driving/{A[0]},{A[1]};{B[0]},{B[1]}"
    r = andorra_client.get(path, params={"annotations": "duration,energy,nodes"})
    assert set(r.json()["routes"][0]["legs"][0]["annotation"]) == {"duration", "energy"}
    bad = andorra_client.get(path, params={"annotations": "duration,colour"})
    assert bad.status_code == 400 and bad.json()["code"] == "InvalidOptions"
    assert "colour" in bad.json()["message"]


def test_each_leg_departs_and_arrives(andorra_client):
    path = f"/route/v1/driving/{A[0]},{A[1]};{C[0]},{C[1]};{B[0]},{B[1]}"
    body = andorra_client.get(path, params={"steps": "true", "geometries": "geojson"}).json()
    legs = body["routes"][0]["legs"]
    assert len(legs) == 2
    for leg in legs:
        assert leg["steps"][0]["maneuver"]["type"] == "depart"
        assert leg["steps"][-1]["maneuver"]["type"] == "arrive"
        assert leg["steps"][0]["geometry"]["type"] == "LineString"
    arrive = legs[0]["steps"][-1]["maneuver"]["location"]
    assert arrive == body["waypoints"][1]["location"]


@pytest.mark.parametrize(
    ("before", "after", "expected"),
    [(0, 5, "straight"), (0, 40, "slight right"), (0, 90, "right"), (0, 150, "sharp right"),
     (0, 180, "uturn"), (350, 300, "slight left"), (10, 280, "left"), (90, 300, "sharp left")],
)  # fmt: skip
def test_modifier_of_a_turn(before, after, expected):
    """OSRM's modifiers by turn angle: straight under 20°, slight under 60°, sharp from
    140°, uturn from 170° (the thresholds of app/routing/guidance.py)."""
    assert modifier(turn_deg(before, after)) == expected


def test_bearing_of_known_directions():
    """Due east along the equator is 90°, due north 0°, south-west from (1, 1) to (0, 0)
    about 225°."""
    assert float(bearing_deg(0, 0, 1, 0)) == pytest.approx(90.0)
    assert float(bearing_deg(0, 0, 0, 1)) == pytest.approx(0.0)
    assert float(bearing_deg(1, 1, 0, 0)) == pytest.approx(225.0, abs=0.1)

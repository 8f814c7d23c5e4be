"""HTTP contract of GET /vehicles and POST /energy (issue 3)."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.main import create_app


@pytest.fixture(scope="module")
def client():
    return TestClient(create_app())


def test_vehicles_lists_catalogue_with_sources(client):
    r = client.get("/vehicles")
    assert r.status_code == 200
    names = [v["name"] for v in r.json()["vehicles"]]
    assert names == ["bolt-2017", "leaf-2013", "zoe-2022"]
    leaf = r.json()["vehicles"][1]["parameters"]
    assert leaf["glider"]["mass_kg"]["unit"] == "kg"
    assert leaf["glider"]["mass_kg"]["source"]


def test_energy_of_cycle(client):
    r = client.post("/energy", json={"vehicle": "leaf-2013", "cycle": "udds505"})
    assert r.status_code == 200
    body = r.json()
    # the 505 is 5.78 km in 505 s (FASTSim's udds.csv, first 505 s)
    assert body["distance_m"] == pytest.approx(5779.3, abs=0.5)
    assert body["time_s"] == 505.0
    t = body["tractive_kj"]
    assert t["net"] == pytest.approx(t["propel"] + t["brake"])
    assert t["net"] == pytest.approx(t["rolling"] + t["drag"] + t["inertia"] + t["grade"], abs=1e-6)
    assert body["accessory_kj"] == pytest.approx(0.3 * 505)
    assert body["terminal_kj"] > t["net"]
    assert body["soc_end"] < body["soc_start"]
    assert body["feasible"] is True


def test_energy_of_profile_with_default_grade(client):
    r = client.post(
        "/energy",
        json={"vehicle": "zoe-2022", "profile": {"t_s": [0, 1, 2, 3], "v_mps": [0, 1, 2, 2]}},
    )
    assert r.status_code == 200
    assert r.json()["tractive_kj"]["grade"] == 0.0


@pytest.mark.parametrize(
    ("payload", "loc"),
    [
        ({"vehicle": "tesla", "cycle": "udds"}, ["body", "vehicle"]),
        (
            {"vehicle": "leaf-2013", "profile": {"t_s": [0, 1, 2], "v_mps": [0, 1]}},
            ["body", "profile", "v_mps"],
        ),
        (
            {
                "vehicle": "leaf-2013",
                "profile": {"t_s": [0, 1, 2], "v_mps": [0, 1, 1], "grade": [0]},
            },
            ["body", "profile", "grade"],
        ),
        (
            {"vehicle": "leaf-2013", "profile": {"t_s": [0, 2, 1], "v_mps": [0, 1, 1]}},
            ["body", "profile", "t_s", 2],
        ),
        (
            {"vehicle": "leaf-2013", "profile": {"t_s": [0, 1, 2], "v_mps": [0, -1, 1]}},
            ["body", "profile", "v_mps", 1],
        ),
    ],
)
def test_bad_input_is_422_naming_the_field(client, payload, loc):
    r = client.post("/energy", json=payload)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc


def test_nan_is_422_naming_the_sample(client):
    """JSON has no NaN, but Python's parser accepts the token: it must not reach the model."""
    raw = '{"vehicle": "leaf-2013", "profile": {"t_s": [0, 1, 2], "v_mps": [0, NaN, 1]}}'
    r = client.post("/energy", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:3] == ["body", "profile", "v_mps"]


def test_schema_errors_are_422(client):
    assert client.post("/energy", json={"vehicle": "leaf-2013"}).status_code == 422
    assert client.post("/energy", json={"vehicle": "leaf-2013", "cycle": "us06"}).status_code == 422


def test_trace_beyond_power_is_reported(client):
    t = [i * 0.1 for i in range(60)]
    v = [min(7.0 * x, 28.0) for x in t]
    r = client.post("/energy", json={"vehicle": "leaf-2013", "profile": {"t_s": t, "v_mps": v}})
    assert r.status_code == 200
    assert r.json()["feasible"] is False
    assert "cannot follow" in r.json()["message"]


def test_synthesize_with_vehicle_adds_energy(client):
    """The constrained 1.5 m/s² mode (398.66 m in 35.49 s) nets 110.4 kJ at the Leaf's wheels."""
    body = {
        "segments": [{"length_m": 398.66, "speed_kph": 130, "stop_at_end": True}],
        "max_accel": 1.5,
        "duration_s": 35.49,
        "vehicle": "leaf-2013",
    }
    r = client.post("/synthesize", json=body)
    assert r.status_code == 200, r.text
    assert r.json()["energy"]["tractive_kj"]["net"] == pytest.approx(110.4, abs=0.15)
    assert client.post("/synthesize", json={**body, "vehicle": None}).json()["energy"] is None
    bad = client.post("/synthesize", json={**body, "vehicle": "tesla"})
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["loc"] == ["body", "vehicle"]

"""``POST /synthesize``: the HTTP contract of issue 2 and its 422s."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.api.synthesize import MAX_SEGMENTS
from app.main import create_app
from app.settings import Settings


@pytest.fixture(scope="module")
def client():
    return TestClient(create_app(Settings()))


def _errors(resp):
    assert resp.status_code == 422, resp.text
    return resp.json()["detail"]


def test_contract_fields_and_thesis_mode(client):
    # 0 → 90 → 0 km/h at 1.5 m/s² over its critical distance: 42.0 s (docs/model.md §1).
    body = {
        "segments": [
            {"length_m": 578.3, "speed_kph": 90, "grade": 0.0, "stop_at_end": False, "dwell_s": 0}
        ],
        "max_accel": 1.5,
        "duration_s": None,
        "dt_s": 0.1,
    }
    resp = client.post("/synthesize", json=body)
    assert resp.status_code == 200, resp.text
    data = resp.json()
    for key in (
        "time_s",
        "distance_m",
        "peak_speed_kph",
        "rms_speed_kph",
        "mean_positive_accel_mps2",
        "peak_isp_m2ps3",
        "samples",
    ):
        assert key in data
    assert set(data["samples"]) == {"t_s", "x_m", "v_mps", "a_mps2", "grade"}
    assert data["time_s"] == pytest.approx(42.0, abs=0.01)
    assert data["distance_m"] == pytest.approx(578.3, abs=1e-6)
    assert data["peak_speed_kph"] == pytest.approx(90.0, abs=1e-6)
    n = len(data["samples"]["t_s"])
    assert all(len(v) == n for v in data["samples"].values())
    assert data["samples"]["t_s"][-1] == pytest.approx(data["time_s"])


def test_duration_constrained_mode(client):
    # d = 398.66 m and T = 35.482 s at 2.5 m/s²: cruise 53.1 km/h (thesis §1.7).
    body = {
        "segments": [{"length_m": 398.66, "speed_kph": 120}],
        "max_accel": 2.5,
        "duration_s": 35.482,
    }
    data = client.post("/synthesize", json=body).json()
    assert data["cruise_speed_kph"] == pytest.approx(53.1, abs=0.05)
    assert data["time_s"] == pytest.approx(35.482, abs=1e-6)


@pytest.mark.parametrize(
    ("segment", "field"),
    [
        ({"length_m": -5, "speed_kph": 50}, "length_m"),
        ({"speed_kph": 50}, "length_m"),
        ({"length_m": 100, "speed_kph": 0}, "speed_kph"),
        ({"length_m": 100, "speed_kph": -20}, "speed_kph"),
        ({"length_m": 100, "speed_kph": "fast"}, "speed_kph"),
        ({"length_m": float("nan"), "speed_kph": 50}, "length_m"),
    ],
)
def test_bad_segments_name_the_field(client, segment, field):
    resp = client.post(
        "/synthesize",
        content=__import__("json").dumps({"segments": [segment], "max_accel": 2.0}, allow_nan=True),
        headers={"content-type": "application/json"},
    )
    errs = _errors(resp)
    assert any(e["loc"][:4] == ["body", "segments", 0, field] for e in errs), errs


@pytest.mark.parametrize("accel", [0.1, 0.29, 6.01, 100])
def test_accel_outside_range(client, accel):
    errs = _errors(
        client.post(
            "/synthesize",
            json={"segments": [{"length_m": 100, "speed_kph": 50}], "max_accel": accel},
        )
    )
    assert errs[0]["loc"] == ["body", "max_accel"]


def test_unreachable_duration_names_the_minimum(client):
    errs = _errors(
        client.post(
            "/synthesize",
            json={
                "segments": [{"length_m": 398.66, "speed_kph": 120}],
                "max_accel": 1.5,
                "duration_s": 20,
            },
        )
    )
    assert errs[0]["loc"] == ["body", "duration_s"]
    assert "shortest achievable is" in errs[0]["msg"]


def test_empty_and_oversized_segment_lists(client):
    assert _errors(client.post("/synthesize", json={"segments": []}))[0]["loc"] == [
        "body",
        "segments",
    ]
    many = [{"length_m": 10, "speed_kph": 50}] * (MAX_SEGMENTS + 1)
    errs = _errors(client.post("/synthesize", json={"segments": many}))
    assert errs[0]["loc"] == ["body", "segments"]
    assert str(MAX_SEGMENTS) in errs[0]["msg"]


def test_zero_length_route_and_dwell_without_stop(client):
    errs = _errors(client.post("/synthesize", json={"segments": [{"length_m": 0, "speed_kph": 5}]}))
    assert errs[0]["loc"] == ["body", "segments"]
    errs = _errors(
        client.post(
            "/synthesize", json={"segments": [{"length_m": 10, "speed_kph": 5, "dwell_s": 3}]}
        )
    )
    assert errs[0]["loc"][:3] == ["body", "segments", 0]


def test_too_many_samples_is_a_422_not_a_memory_blowup(client):
    # 5000 stops with an hour of dwell each, sampled at 0.01 s: ~1.8e9 samples.
    many = [{"length_m": 10, "speed_kph": 50, "stop_at_end": True, "dwell_s": 3600}] * MAX_SEGMENTS
    errs = _errors(client.post("/synthesize", json={"segments": many, "dt_s": 0.01}))
    assert errs[0]["loc"] == ["body", "dt_s"]


def test_stop_dwell_in_response(client):
    data = client.post(
        "/synthesize",
        json={
            "segments": [
                {"length_m": 300, "speed_kph": 50, "stop_at_end": True, "dwell_s": 25},
                {"length_m": 300, "speed_kph": 50},
            ]
        },
    ).json()
    assert data["stops"] == 2
    assert data["dwell_s"] == 25

"""Cache safety (rebuild on input change, truncation, killed and concurrent builds) and HTTP."""

from __future__ import annotations

import gzip
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.graph import default_data_dir, region_from_files
from app.graph.cache import cache_key, load_or_build
from app.main import create_app
from app.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def monaco_copy(tmp_path):
    """A custom region from a copy of the Monaco XML (plain .osm, editable) and its DEM."""
    osm = tmp_path / "monaco.osm"
    osm.write_bytes(gzip.decompress((default_data_dir() / "osm" / "monaco.osm.gz").read_bytes()))
    dem = default_data_dir() / "dem" / "N43E007.hgt.zip"
    return region_from_files("monaco-copy", [osm], [dem], "MC")


def test_rebuild_on_input_change(monaco_copy, tmp_path):
    cache = tmp_path / "cache"
    r1 = load_or_build(monaco_copy, cache)
    tagged1 = int(r1.edge_speed_tagged.sum())
    osm = monaco_copy.osm_files[0]
    text = osm.read_text()
    # Tag every way as 30 km/h: a new input, so a new key and a rebuilt graph.
    osm.write_text(text
                   .replace("</way>", '<tag k="maxspeed" v="30"/></way>'))  # fmt: skip
    key2 = cache_key(monaco_copy)
    r2 = load_or_build(monaco_copy, cache)
    assert r2.meta["key"] == key2 != r1.meta["key"]
    assert int(r2.edge_speed_tagged.sum()) > tagged1
    assert sorted(p.name for p in cache.glob("monaco-copy.*") if p.is_dir()) == [
        f"monaco-copy.{key2[:16]}"
    ]


def test_truncated_file_is_rebuilt(monaco_copy, tmp_path):
    cache = tmp_path / "cache"
    r1 = load_or_build(monaco_copy, cache)
    n_edges = r1.n_edges
    d = cache / f"monaco-copy.{r1.meta['key'][:16]}"
    del r1
    victim = d / "edge_length_m.npy"
    victim.write_bytes(victim.read_bytes()[:200])
    r2 = load_or_build(monaco_copy, cache)
    assert r2.n_edges == n_edges and (r2.edge_length_m > 0).all()
    # A flipped byte of the same size is caught by the checksum.
    victim = d / "edge_grade.npy"
    raw = bytearray(victim.read_bytes())
    raw[-1] ^= 0xFF
    victim.write_bytes(bytes(raw))
    r3 = load_or_build(monaco_copy, cache)
    assert r3.n_edges == n_edges


def _build_cmd(cache: Path, osm: Path, dem: Path) -> list[str]:
    return [sys.executable, "-m", "app.cli", "build", "monaco-copy", "--osm", str(osm),
            "--dem", str(dem), "--country", "MC", "--cache-dir", str(cache)]  # fmt: skip


def test_killed_build_leaves_no_corrupt_cache(monaco_copy, tmp_path):
    cache = tmp_path / "cache"
    cmd = _build_cmd(cache, monaco_copy.osm_files[0], monaco_copy.dem_files[0])
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    time.sleep(2.5)  # inside the build (imports + OSM read take longer than this)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finals = [p for p in cache.glob("monaco-copy.*") if p.is_dir()]
    for d in finals:  # if the kill came after the rename, the entry is complete
        meta = json.loads((d / "meta.json").read_text())
        assert all((d / f"{n}.npy").stat().st_size == s["bytes"] for n, s in meta["arrays"].items())
    r = load_or_build(monaco_copy, cache)
    assert r.n_edges > 600
    assert not list(cache.glob(".tmp-monaco-copy-*"))


def test_two_builders_do_not_corrupt_each_other(monaco_copy, tmp_path):
    cache = tmp_path / "cache"
    cmd = _build_cmd(cache, monaco_copy.osm_files[0], monaco_copy.dem_files[0])
    procs = [subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
             for _ in range(2)]  # fmt: skip
    outs = [p.communicate(timeout=120)[0].decode() for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    finals = [p for p in cache.glob("monaco-copy.*") if p.is_dir()]
    assert len(finals) == 1
    r = load_or_build(monaco_copy, cache)  # verifies every checksum
    assert r.n_edges > 600 and outs[0].split(",")[:2] == outs[1].split(",")[:2]


def test_warm_load_is_fast(andorra, graph_cache):
    from app.graph import load_region

    t = time.perf_counter()
    r = load_region("andorra", cache_dir=graph_cache)
    dt = time.perf_counter() - t
    print(f"andorra warm load {dt * 1000:.1f} ms")
    assert r.n_edges == andorra.n_edges
    assert dt < 0.5


def test_data_fetch_fails_fast_without_internet(tmp_path):
    t = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "data", "fetch", "monaco", "--data-dir", str(tmp_path),
         "--timeout", "3"],
        cwd=ROOT, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    dt = time.perf_counter() - t
    if proc.returncode == 0:  # a machine with internet: the files arrived
        assert (tmp_path / "osm" / "monaco.osm.gz").is_file()
        return
    assert proc.returncode == 1
    assert "could not download osm/monaco.osm.gz" in proc.stderr
    assert dt < 30
    assert not list(tmp_path.rglob("*.part-*"))


def test_data_fetch_andorra_names_geofabriks_current_file(tmp_path):
    """The default Andorra is fetched from Geofabrik's current extract, saved under the
    name the region reads first; a data folder that already holds the region (the 2021
    copy in ../shared/data) downloads nothing."""
    fetch = [sys.executable, "-m", "app.cli", "data", "fetch", "andorra", "--timeout", "3"]
    have = subprocess.run([*fetch, "--data-dir", str(default_data_dir())], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert have.returncode == 0 and "0 file(s) downloaded" in have.stdout, have.stderr
    empty = subprocess.run([*fetch, "--data-dir", str(tmp_path)], cwd=ROOT,
                           capture_output=True, text=True, timeout=60)  # fmt: skip
    if empty.returncode == 0:  # a machine with internet: the current extract arrived
        assert (tmp_path / "osm" / "andorra-latest.osm.pbf").is_file()
        return
    assert "could not download osm/andorra-latest.osm.pbf" in empty.stderr
    assert "https://download.geofabrik.de/europe/andorra-latest.osm.pbf" in empty.stderr


@pytest.fixture(scope="module")
def client(andorra, monaco, helsinki, graph_cache):
    settings = Settings(regions=("andorra", "monaco", "helsinki"), cache_dir=graph_cache)
    with TestClient(create_app(settings)) as c:
        yield c


def test_get_regions(client, andorra):
    body = client.get("/regions").json()
    assert [r["name"] for r in body] == ["andorra", "helsinki", "monaco"]
    a = body[0]
    assert set(a) == {"name", "nodes", "edges", "bbox", "has_elevation", "stops", "grade",
                      "speed_limit_source", "speed_source", "elevation", "warnings",
                      "turn_restrictions", "charging_stations"}  # fmt: skip
    # amenity=charging_station (pyosmium count): Andorra 2021 3, Helsinki 4, none tagged
    # with socket:* (app/graph/stations.py keeps them, with no connector).
    for r, n in ((a, 3), (body[1], 4)):
        c = r["charging_stations"]
        assert c["stations"] + c["left_out"] == n and c["with_connectors"] == 0
    assert a["nodes"] == andorra.n_nodes and a["edges"] == andorra.n_road_edges
    # type=restriction relations (pyosmium count): Helsinki 45, Andorra 2021 65 (data
    # README; the 2013 extract had none), of which this builder applies 55 (issue 19).
    t = a["turn_restrictions"]
    assert t["parsed"] == 65 and t["applied"] == 55 and sum(t["skipped"].values()) == 10
    h = body[1]["turn_restrictions"]
    assert h["parsed"] == 45 and h["applied"] + sum(h["skipped"].values()) == 45
    assert sum(a["speed_source"].values()) == a["edges"]
    assert set(a["stops"]) == {"signal", "stop", "give_way", "roundabout"}
    assert set(a["grade"]) == {"mean_abs", "p95_abs", "max_abs"}
    assert a["has_elevation"] is True and body[1]["has_elevation"] is False
    # Where heights and speed limits come from (issue 12).
    assert a["elevation"]["coverage"] == 1.0 and body[1]["elevation"]["coverage"] == 0.0
    assert any("no elevation" in w for w in body[1]["warnings"])
    for r in body:
        assert sum(r["speed_source"].values()) == r["edges"]
        assert r["speed_source"]["tag"] == r["speed_limit_source"]["tagged"]
    w, s, e, n = a["bbox"]
    assert 1.4 < w < e < 1.8 and 42.4 < s < n < 42.7


def test_get_edges(client):
    resp = client.get("/edges", params={"region": "andorra", "bbox": "1.52,42.50,1.54,42.52"})
    assert resp.status_code == 200
    fc = resp.json()
    assert fc["type"] == "FeatureCollection" and len(fc["features"]) > 10
    props = fc["features"][0]["properties"]
    for key in ("u", "v", "key", "length_m", "speed_kph", "grade", "rise_m", "fall_m",
                "structure", "highway", "end_stop", "speed_source"):  # fmt: skip
        assert key in props
    sources = {f["properties"]["speed_source"] for f in fc["features"]}
    assert sources <= {"tag", "rule_urban", "rule_rural", "rule_road_class"}
    assert all(
        f["properties"]["speed_tagged"] == (f["properties"]["speed_source"] == "tag")
        for f in fc["features"]
    )
    assert fc["features"][0]["geometry"]["type"] == "LineString"
    stops = {f["properties"]["end_stop"] for f in fc["features"]}
    assert stops <= {None, "signal", "stop", "give_way", "roundabout"}


@pytest.mark.parametrize(
    ("params", "status", "field"),
    [
        ({"region": "atlantis", "bbox": "1,42,2,43"}, 404, "region"),
        ({"region": "andorra", "bbox": "1,42,2"}, 422, "bbox"),
        ({"region": "andorra", "bbox": "a,b,c,d"}, 422, "bbox"),
        ({"region": "andorra", "bbox": "2,42,1,43"}, 422, "bbox"),
        ({"region": "andorra", "bbox": "1,42,2,nan"}, 422, "bbox"),
        ({"region": "andorra", "bbox": "1,42,200,43"}, 422, "bbox"),
        ({"region": "andorra"}, 422, "bbox"),
        ({"bbox": "1,42,2,43"}, 422, "region"),
    ],
)
def test_bad_edges_queries(client, params, status, field):
    resp = client.get("/edges", params=params)
    assert resp.status_code == status
    assert resp.json()["detail"][0]["loc"] == ["query", field]


def test_edges_cap(client):
    client.app.state.max_edge_features = 100
    try:
        resp = client.get("/edges", params={"region": "andorra", "bbox": "1.4,42.4,1.8,42.7"})
    finally:
        del client.app.state.max_edge_features
    assert resp.status_code == 422
    assert "cap of 100" in resp.json()["detail"][0]["msg"]

"""Custom regions are first-class: built from files, served by name, served from a prebuilt
cache without the files, and every bad input named in one line."""

from __future__ import annotations

import gzip
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.cli import main as cli
from app.graph import default_data_dir, load_region, region_from_files
from app.graph.cache import load_or_build

ROOT = Path(__file__).resolve().parents[2]
OSM = default_data_dir() / "osm"
DEM = default_data_dir() / "dem"


def _one_line_error(capsys, argv: list[str]) -> str:
    """The message of a failed command: one line on stderr besides the progress bar."""
    assert cli(argv) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    lines = [ln for ln in lines if not ln.startswith("building ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_build_then_serve_by_name(tmp_path, capsys):
    """`ecoroute build krems --osm ... --country AT` then `ecoroute serve --region krems`:
    the spec is remembered with the cache; the build warns about what Krems lacks."""
    cache = tmp_path / "cache"
    argv = ["build", "krems", "--osm", str(OSM / "krems.osm.gz"), "--country", "AT",
            "--cache-dir", str(cache)]  # fmt: skip
    assert cli(argv) == 0
    out = capsys.readouterr()
    print(out.out, out.err)
    assert "elevation coverage 0.0 %" in out.out
    assert "has no elevation (no DEM file)" in out.err
    assert "largest strongly connected road network keeps only 76 %" in out.err
    r = load_region("krems", cache_dir=cache)  # not a built-in, not in a regions file
    assert r.name == "krems" and r.meta["spec"]["country"] == "AT" and r.n_edges > 600

    port = _free_port()
    cmd = [sys.executable, "-m", "app.cli", "serve", "--region", "krems", "--port", str(port),
           "--cache-dir", str(cache), "--log-level", "warning"]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        body = _poll(f"http://127.0.0.1:{port}/regions", proc)
        basemap = httpx.get(f"http://127.0.0.1:{port}/basemap?region=krems", timeout=120.0)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    (krems,) = body
    assert krems["name"] == "krems" and krems["edges"] == r.n_road_edges
    assert krems["elevation"]["coverage"] == 0.0 and krems["speed_source"]["rule_urban"] > 0
    assert basemap.status_code == 200 and basemap.json()["region"] == "krems"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _poll(url: str, proc: subprocess.Popen, timeout_s: float = 120.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if proc.poll() is not None:
            pytest.fail(f"server exited {proc.returncode}: {proc.stderr.read().decode()}")
        try:
            return httpx.get(url, timeout=2.0).json()
        except httpx.HTTPError:
            time.sleep(0.5)
    pytest.fail(f"no answer from {url} in {timeout_s} s")


def test_prebuilt_cache_serves_without_inputs(tmp_path, capsys):
    """Build a region from a copy of the Monaco files, delete the copy: the region still
    loads by name from the cache, saying it cannot check it against its inputs."""
    osm = tmp_path / "monaco.osm.gz"
    shutil.copy(OSM / "monaco.osm.gz", osm)
    cache = tmp_path / "cache"
    built = load_or_build(region_from_files("mc", [osm], [DEM / "N43E007.hgt.zip"], "MC"), cache)
    osm.unlink()
    r = load_region("mc", cache_dir=cache)
    assert r.n_edges == built.n_edges and r.has_elevation
    assert any("without its input files" in w and str(osm) in w for w in r.meta["warnings"])
    # Without a cache either, the message names the file and what to do.
    err = _one_line_error(capsys, ["serve", "--region", "andorra", "--cache-dir", str(cache),
                                   "--data-dir", str(tmp_path / "nowhere")])  # fmt: skip
    assert "nowhere/osm/andorra-latest.osm.pbf" in err and "ecoroute data fetch andorra" in err


def test_a_2013_andorra_cache_is_not_served_as_the_default(andorra, graph_cache, tmp_path):
    """The default `andorra` moved from the 2013 extract to the 2021 one (issue 19). A cache
    built from 2013 under that name is neither loaded for the 2021 files (the key hashes the
    files' contents) nor served when the files the spec names now are missing."""
    from app.graph import get_region
    from app.graph.regions import InputFileError, RegionSpec

    cache = tmp_path / "cache"
    dem = (DEM / "N42E001.hgt.zip",)
    old = load_or_build(RegionSpec("andorra", (OSM / "andorra.osm.pbf",), dem, "AD"), cache)
    assert old.n_nodes != andorra.n_nodes  # 1 387 against 2 113: the two builds differ
    # Files missing (a data folder holding only the 2013 extract): a clear error, not 2013.
    data = tmp_path / "data"
    (data / "osm").mkdir(parents=True)
    (data / "osm" / "andorra.osm.pbf").symlink_to(OSM / "andorra.osm.pbf")
    with pytest.raises(InputFileError, match=r"built from other files \(andorra\.osm\.pbf"):
        load_or_build(get_region("andorra", data_dir=data), cache)
    # Files present: the 2021 build (copied from the session's cache, not rebuilt here) is
    # the one loaded, beside the 2013 one left under the same name.
    (built,) = [d for d in graph_cache.glob("andorra.*") if d.is_dir()]
    shutil.copytree(built, cache / built.name)
    r = load_or_build(get_region("andorra"), cache)
    assert r.n_nodes == andorra.n_nodes and r.meta["key"] != old.meta["key"]
    assert Path(r.meta["spec"]["osm"][0]).name == "andorra-2021.osm.pbf"
    assert len([d for d in cache.glob("andorra.*") if d.is_dir()]) == 2


def test_unknown_region_says_how_to_build_it(tmp_path, capsys):
    err = _one_line_error(capsys, ["serve", "--region", "gorges", "--cache-dir", str(tmp_path)])
    assert "unknown region 'gorges'" in err and "ecoroute build gorges --osm FILE" in err


def _bad_inputs(tmp: Path) -> dict[str, tuple[list[str], Path, str]]:
    """Name -> (build arguments, the file the message must name, a word it must hold)."""
    monaco = gzip.decompress((OSM / "monaco.osm.gz").read_bytes())
    (tmp / "truncated.osm.gz").write_bytes(gzip.compress(monaco)[:200_000])
    (tmp / "truncated.osm").write_bytes(monaco[: len(monaco) // 2])
    (tmp / "truncated.osm.pbf").write_bytes((OSM / "andorra.osm.pbf").read_bytes()[:100_000])
    (tmp / "notes.osm.pbf").write_text("not an OSM file\n")
    (tmp / "empty.osm").write_bytes(b"")
    (tmp / "folder.osm").mkdir()
    (tmp / "truncated.hgt.zip").write_bytes((DEM / "N43E007.hgt.zip").read_bytes()[:500_000])
    (tmp / "notes.tif").write_text("not a raster\n")
    good_osm, good_dem = str(OSM / "monaco.osm.gz"), str(DEM / "N43E007.hgt.zip")
    cases = {
        "missing osm": (tmp / "missing.osm.pbf", good_dem, "missing"),
        "truncated gz": (tmp / "truncated.osm.gz", None, "cannot be read as OSM"),
        "truncated xml": (tmp / "truncated.osm", None, "cannot be read as OSM"),
        "truncated pbf": (tmp / "truncated.osm.pbf", None, "cannot be read as OSM"),
        "not osm": (tmp / "notes.osm.pbf", None, "cannot be read as OSM"),
        "empty osm": (tmp / "empty.osm", None, "is empty"),
        "directory": (tmp / "folder.osm", None, "is not a file"),
        "missing dem": (good_osm, tmp / "N43E007.hgt", "missing"),
        "truncated dem zip": (good_osm, tmp / "truncated.hgt.zip", "zip"),
        "not a dem": (good_osm, tmp / "notes.tif", "not a readable DEM raster"),
    }
    out = {}
    for name, (osm, dem, word) in cases.items():
        argv = ["build", "bad", "--osm", str(osm), "--country", "MC",
                "--cache-dir", str(tmp / "cache")]  # fmt: skip
        if dem is not None:
            argv += ["--dem", str(dem)]
        bad = Path(dem) if "dem" in name else Path(osm)
        out[name] = (argv, bad, word)
    return out


@pytest.mark.parametrize(
    "case",
    ["missing osm", "truncated gz", "truncated xml", "truncated pbf", "not osm", "empty osm",
     "directory", "missing dem", "truncated dem zip", "not a dem"],
)  # fmt: skip
def test_bad_input_gives_one_line_naming_the_file(tmp_path, capsys, case):
    argv, bad, word = _bad_inputs(tmp_path)[case]
    err = _one_line_error(capsys, argv)
    print(err)
    assert err.startswith("ecoroute build: ") and str(bad) in err and word in err
    left = [p for p in (tmp_path / "cache").glob("*bad*") if p.is_dir()]
    assert not left  # nothing half-built left behind


def test_scc_warning_only_past_20_percent(krems, andorra):
    """Krems' clip keeps 76 % of its drivable length in the largest strongly connected
    component (one-way ramps of the S5 cut at the border): warned. Andorra keeps 99.8 % (2021;
    the 2013 extract 99.5 %)."""
    k, a = krems.meta["scc"], andorra.meta["scc"]
    print("krems", k, "andorra", a)
    assert k["kept_length_share"] < 0.80 and a["kept_length_share"] > 0.99
    assert any("keeps only 76 %" in w for w in krems.meta["warnings"])
    assert not any("strongly connected" in w for w in andorra.meta["warnings"])

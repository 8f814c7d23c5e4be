"""A read-only graph cache serves everything (issue 21, item 4): what `ecoroute build`
wrote (graph, hierarchy order, basemap) is all a server needs, as docker/compose mounts
it. As root the cache is bind-mounted read-only (a real read-only file system, which
chmod is not for root); otherwise its files lose their write bits."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.cli import main as cli
from app.graph import default_data_dir
from app.main import create_app
from app.settings import Settings


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    cache = tmp_path_factory.mktemp("cache")
    osm = default_data_dir() / "osm" / "monaco.osm.gz"
    assert cli(["build", "ro-monaco", "--osm", str(osm), "--country", "MC",
                "--cache-dir", str(cache)]) == 0  # fmt: skip
    assert list((cache / "basemap").glob("ro-monaco.*.json.gz"))  # written at build time
    return cache


@contextlib.contextmanager
def read_only(src: Path, dst: Path):
    """``src``'s files at ``dst``, read-only."""
    shutil.copytree(src, dst / "rw")
    if os.geteuid() == 0:
        ro = dst / "ro"
        ro.mkdir()
        if subprocess.run(["mount", "--bind", str(dst / "rw"), str(ro)]).returncode != 0:
            pytest.skip("cannot bind-mount here")
        try:
            subprocess.run(["mount", "-o", "remount,bind,ro", str(ro)], check=True)
            yield ro
        finally:
            # lazily: the region arrays mapped from it may still be open
            subprocess.run(["umount", "-l", str(ro)], check=False)
    else:
        for p in [dst / "rw", *(dst / "rw").rglob("*")]:
            p.chmod(p.stat().st_mode & ~0o222)
        yield dst / "rw"


def _serves(cache: Path) -> None:
    with pytest.raises(OSError):
        (cache / "probe").write_text("x")
    app = create_app(Settings(cache_dir=cache, regions=["ro-monaco"]))
    with TestClient(app) as c:
        deadline = time.monotonic() + 120
        while c.get("/ready").status_code != 200:  # the default weight set warming
            assert time.monotonic() < deadline, c.get("/ready").json()
            time.sleep(0.2)
        base = c.get("/basemap", params={"region": "ro-monaco"})
        assert base.status_code == 200 and base.json()["type"] == "FeatureCollection"
        r = c.post("/route", json={"origin": {"lat": 43.7310, "lon": 7.4190},
                                   "destination": {"lat": 43.7440, "lon": 7.4290}})  # fmt: skip
        assert r.status_code == 200, r.text
        assert c.get("/map").status_code == 200


def test_a_read_only_cache_serves_the_map_routes_and_the_basemap(built, tmp_path):
    with read_only(built, tmp_path) as cache:
        _serves(cache)


def test_a_read_only_cache_without_a_basemap_draws_it_unkept(built, tmp_path):
    """A cache built before the basemap was written at build time: the server draws it
    in memory (it was a 500, the cache's folder being read-only)."""
    shutil.copytree(built, tmp_path / "src")
    shutil.rmtree(tmp_path / "src" / "basemap")
    with read_only(tmp_path / "src", tmp_path) as cache:
        _serves(cache)
        assert not (cache / "basemap").exists()

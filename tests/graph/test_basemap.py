"""The map page's basemap from the real Andorra extract, and ``GET /basemap``.

Expected facts (counted in ``osm/andorra.osm.pbf``, 2013, with pyosmium): 7 towns and
32 villages mapped as place nodes (Andorra la Vella and Encamp among the towns), 81
``natural=water`` and 46 ``landuse=forest`` ways, 294 buildings, about 1,600 highway ways.
So the layers are checked on that extract (region ``andorra-2013``); ``GET /basemap``
serves the default (2021) one.
"""

from __future__ import annotations

import gzip
from collections import Counter

import numpy as np
import orjson
import pytest
from fastapi.testclient import TestClient

from app.graph import get_region
from app.graph.basemap import BASEMAP_VERSION, build_basemap, load_basemap
from app.main import create_app
from app.settings import Settings


@pytest.fixture(scope="module")
def basemap():
    return build_basemap(get_region("andorra-2013"))


def _coords(geom):
    return np.asarray(geom["coordinates"], dtype=object)


def test_layers_of_the_andorra_extract(basemap, andorra_2013):
    feats = basemap["features"]
    layers = Counter(f["properties"]["layer"] for f in feats)
    assert layers["road"] > 1500  # every highway way drawn, footpaths included
    assert layers["water"] >= 81 and layers["landuse"] >= 46 and layers["building"] > 200
    assert layers["place"] >= 39 and layers["label"] > 100
    roads = Counter(f["properties"]["class"] for f in feats if f["properties"]["layer"] == "road")
    assert {"primary", "secondary", "minor", "service", "track", "path"} <= set(roads)
    places = {f["properties"]["name"]: f["properties"]["class"] for f in feats
              if f["properties"]["layer"] == "place"}  # fmt: skip
    assert places["Andorra la Vella"] == "town" and places["Encamp"] == "town"
    # No mapper's placeholder is printed on the map.
    names = {f["properties"]["name"] for f in feats if f["properties"]["layer"] == "label"}
    assert not {n for n in names if n.upper() == "FIXME"}
    # Everything lies around the routing graph (the extract is clipped to the country).
    w, s, e, n = andorra_2013.bbox
    for f in feats:
        xy = np.asarray(_flatten(f["geometry"]["coordinates"]))
        assert (xy[:, 0] > w - 0.1).all() and (xy[:, 0] < e + 0.1).all()
        assert (xy[:, 1] > s - 0.1).all() and (xy[:, 1] < n + 0.1).all()


def _flatten(coords):
    if coords and isinstance(coords[0], (int, float)):
        return [coords]
    return [p for c in coords for p in _flatten(c)]


def test_draw_order_and_label_lines(basemap):
    feats = basemap["features"]
    layer = [f["properties"]["layer"] for f in feats]
    # Areas under lines, minor roads under major ones, names last.
    assert layer.index("road") > max(i for i, x in enumerate(layer) if x == "landuse")
    ranks = ["path", "track", "service", "minor", "tertiary", "secondary", "primary"]
    classes = [f["properties"]["class"] for f in feats if f["properties"]["layer"] == "road"]
    order = [ranks.index(c) for c in classes if c in ranks]
    assert order == sorted(order)
    for f in feats:
        if f["properties"]["layer"] == "label":
            c = f["geometry"]["coordinates"]
            assert c[0][0] <= c[-1][0], "label lines run west to east (text upright)"
            assert f["properties"]["length_m"] >= 60


def test_cache_is_reused_and_replaced(tmp_path, basemap):
    spec = get_region("andorra-2013")
    data = load_basemap(spec, tmp_path)
    files = list((tmp_path / "basemap").glob("andorra-2013.*.json.gz"))
    assert len(files) == 1
    assert orjson.loads(gzip.decompress(data)) == orjson.loads(orjson.dumps(basemap))
    # A stale file (another key) is removed when the current one is written.
    stale = tmp_path / "basemap" / "andorra-2013.0000000000000000.json.gz"
    stale.write_bytes(b"old")
    files[0].unlink()
    assert load_basemap(spec, tmp_path) == data
    assert not stale.exists()
    assert load_basemap(spec, tmp_path) == data  # read back, not rebuilt
    assert BASEMAP_VERSION >= 1


@pytest.fixture(scope="module")
def client(andorra, graph_cache):
    app = create_app(Settings(cache_dir=graph_cache))
    app.state.regions = {"andorra": andorra, "ghost": andorra}
    with TestClient(app) as c:
        yield c


def test_get_basemap(client):
    resp = client.get("/basemap", params={"region": "andorra"})
    assert resp.status_code == 200
    assert resp.headers["content-encoding"] == "gzip"
    assert resp.headers["content-type"] == "application/geo+json"
    fc = resp.json()
    assert fc["type"] == "FeatureCollection" and fc["region"] == "andorra"
    plain = client.get("/basemap", params={"region": "andorra"},
                       headers={"accept-encoding": "identity"})  # fmt: skip
    assert "content-encoding" not in plain.headers and plain.json() == fc


@pytest.mark.parametrize(
    ("params", "status", "words"),
    [
        ({"region": "atlantis"}, 404, "unknown region 'atlantis'"),
        ({"region": "ghost"}, 404, "no OSM extract to draw region 'ghost' from"),
        ({}, 422, "Field required"),
    ],
)
def test_bad_basemap_queries(client, params, status, words):
    resp = client.get("/basemap", params=params)
    assert resp.status_code == status
    detail = resp.json()["detail"][0]
    assert detail["loc"] == ["query", "region"] and words in detail["msg"]

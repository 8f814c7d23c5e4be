"""Build each real region once per session, into a temporary cache."""

from __future__ import annotations

import pytest

from app.graph import load_region


@pytest.fixture(scope="session")
def graph_cache(tmp_path_factory: pytest.TempPathFactory):
    return tmp_path_factory.mktemp("graph_cache")


@pytest.fixture(scope="session")
def andorra(graph_cache):
    """The default Andorra: the June 2021 Geofabrik extract (2 113 nodes, 4 078 edges)."""
    return load_region("andorra", cache_dir=graph_cache)


@pytest.fixture(scope="session")
def andorra_2013(graph_cache):
    """The 2013 Andorra extract (GraphHopper's test file): for figures measured on it."""
    return load_region("andorra-2013", cache_dir=graph_cache)


@pytest.fixture(scope="module")
def andorra_client(andorra):
    """A test client of the app serving the session's Andorra, one app per test module
    (its weight sets and routers with it)."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings())
    app.state.regions = {"andorra": andorra}
    with TestClient(app) as c:
        yield c


@pytest.fixture(scope="session")
def big_cut(tmp_path_factory):
    """The big region's small cut (benchmarks/big_region.py, its first four cells) and its
    stations file: (mosaic, region)."""
    from benchmarks.big_region import big_region_spec, write_big_region

    folder = tmp_path_factory.mktemp("big_region")
    mosaic = write_big_region(folder / "cut.osm.pbf", cells=4)
    return mosaic, load_region(big_region_spec(mosaic.path), cache_dir=folder / "cache")


@pytest.fixture(scope="session")
def monaco(graph_cache):
    return load_region("monaco", cache_dir=graph_cache)


@pytest.fixture(scope="session")
def helsinki(graph_cache):
    return load_region("helsinki", cache_dir=graph_cache)


def _routes_between_random_nodes(rr, vehicle, options, seed):
    """The returned routes of ``rr.route`` between node pairs drawn with ``seed``, without
    end (pairs with no route are skipped)."""
    import numpy as np

    region = rr.region
    rng = np.random.default_rng(seed)
    while True:
        a, b = rng.integers(region.n_nodes, size=2)
        o = rr.snap(float(region.node_lon[a]), float(region.node_lat[a]))
        d = rr.snap(float(region.node_lon[b]), float(region.node_lat[b]))
        try:
            routes, _ = rr.route(o, d, vehicle, options)
        except LookupError:
            continue
        yield routes


@pytest.fixture(scope="session")
def routes_between_random_nodes():
    """A generator function: routes between seeded random node pairs (routing tests)."""
    return _routes_between_random_nodes


def _extract(name: str, country: str, graph_cache):
    from app.graph import default_data_dir, region_from_files

    osm = default_data_dir() / "osm" / f"{name}.osm.gz"
    return load_region(region_from_files(name, [osm], country=country), cache_dir=graph_cache)


@pytest.fixture(scope="session")
def krems(graph_cache):
    """Krems an der Donau (AT): 9 turn restrictions, signals clustered at junctions, no DEM."""
    return _extract("krems", "AT", graph_cache)


@pytest.fixture(scope="session")
def moscow(graph_cache):
    """Northern Moscow (RU): ~100 turn restrictions, signals clustered at junctions, no DEM."""
    return _extract("moscow", "RU", graph_cache)

"""Regions the rules were never tuned on: Krems (AT) and a part of Moscow (RU), no DEM."""

from __future__ import annotations

import pytest

from app.graph import default_data_dir, load_region, region_from_files


@pytest.fixture(scope="session")
def krems_spec():
    return region_from_files("krems", [default_data_dir() / "osm" / "krems.osm.gz"], [], "AT")


@pytest.fixture(scope="session")
def krems(graph_cache, krems_spec):
    return load_region(krems_spec, cache_dir=graph_cache)


@pytest.fixture(scope="session")
def moscow(graph_cache):
    spec = region_from_files("moscow", [default_data_dir() / "osm" / "moscow.osm.gz"], [], "RU")
    return load_region(spec, cache_dir=graph_cache)

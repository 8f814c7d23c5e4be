"""Build each real region once per session, into a temporary cache."""

from __future__ import annotations

import pytest

from app.graph import load_region


@pytest.fixture(scope="session")
def graph_cache(tmp_path_factory: pytest.TempPathFactory):
    return tmp_path_factory.mktemp("graph_cache")


@pytest.fixture(scope="session")
def andorra(graph_cache):
    return load_region("andorra", cache_dir=graph_cache)


@pytest.fixture(scope="session")
def monaco(graph_cache):
    return load_region("monaco", cache_dir=graph_cache)


@pytest.fixture(scope="session")
def helsinki(graph_cache):
    return load_region("helsinki", cache_dir=graph_cache)

"""A real local Dask cluster (2 worker processes) and pairs files on real Andorra."""

from __future__ import annotations

import csv
import logging

import numpy as np
import pytest

from app.batch import Job
from app.graph import default_data_dir

GOOD_PAIRS = 16
SEED = 19

# Rows that are each wrong in one way, with what POST /route answers for the same body.
BAD_ROWS = [
    # id, origin_lat, origin_lon, destination_lat, destination_lon, vehicle, k
    ("nan-lat", "nan", "1.5218", "42.5440", "1.5960", "", ""),
    ("off-region", "48.8566", "2.3522", "42.5440", "1.5960", "", ""),
    ("bad-vehicle", "42.5063", "1.5218", "42.5440", "1.5960", "tesla-roadster", ""),
    ("no-lat", "", "1.5218", "42.5440", "1.5960", "", ""),
    ("not-a-number", "42.5063", "1.52x", "42.5440", "1.5960", "", ""),
    ("k-zero", "42.5063", "1.5218", "42.5440", "1.5960", "", "0"),
    ("same-point", "42.5063", "1.5218", "42.5063", "1.5218", "", ""),
    # soc_start_pct 5 under the default 10 % reserve
    ("reserve-above-start", "42.5063", "1.5218", "42.5440", "1.5960", "", "", "", "", "", "5"),
]


@pytest.fixture(scope="session")
def cluster():
    """A LocalCluster of 2 worker processes, one thread each (what `ecoroute batch` starts)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as c:  # fmt: skip
        yield c


@pytest.fixture(scope="session")
def client(cluster):
    from distributed import Client

    with Client(cluster) as c:
        yield c


@pytest.fixture(scope="session")
def job(andorra, graph_cache) -> Job:
    """The andorra fixture's region, as each worker loads it: from the same cache."""
    return Job("andorra", cache_dir=str(graph_cache), data_dir=str(default_data_dir()))


def _good_rows(region, n: int = GOOD_PAIRS, seed: int = SEED) -> list[tuple]:
    """Graph nodes moved 5-20 m off the network, >= 300 m apart (as bench_route draws them),
    with varied options: vehicle, k, signals, p_red, max_accel, soc_start_pct."""
    from benchmarks.bench_route import pairs_in_band

    rng = np.random.default_rng(seed)
    vehicles = ["", "bolt-2017"]  # few settings: each is a weight set per process
    signals = ["", "red"]
    rows = []
    for i, (o, d, _) in enumerate(pairs_in_band(region, rng, n)):
        rows.append((i, f"{o[1]:.7f}", f"{o[0]:.7f}", f"{d[1]:.7f}", f"{d[0]:.7f}",
                     vehicles[i % 2], "" if i % 3 == 0 else str(1 + i % 3),
                     signals[(i // 2) % 2], "0.3" if i == 5 else "",
                     "1.8" if i == 7 else "", "" if i % 4 else str(40 + 15 * (i % 3))))  # fmt: skip
    return rows


HEADER = ["id", "origin_lat", "origin_lon", "destination_lat", "destination_lon", "vehicle", "k",
          "signals", "p_red", "max_accel", "soc_start_pct"]  # fmt: skip


def _write_csv(path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=HEADER, restval="")
        w.writeheader()
        w.writerows(rows)


@pytest.fixture(scope="session")
def pair_rows(andorra) -> list[tuple]:
    """The good rows (ids 0..GOOD_PAIRS-1) then BAD_ROWS, as dicts of CSV cells."""
    return [dict(zip(HEADER, r, strict=False)) for r in [*_good_rows(andorra), *BAD_ROWS]]


@pytest.fixture(scope="session")
def write_csv():
    """A function: write rows (dicts of HEADER's columns, missing ones empty) to a CSV."""
    return _write_csv


@pytest.fixture(scope="session")
def pairs_csv(tmp_path_factory, pair_rows):
    path = tmp_path_factory.mktemp("pairs") / "pairs.csv"
    _write_csv(path, pair_rows)
    return path

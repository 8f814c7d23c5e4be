"""One batch row is one ``POST /route`` request: the same routes, numbers and errors.

The rows (real Andorra pairs with varied vehicle, k, signals, p_red and max_accel, and
rows each wrong in one way) are routed by ``run_batch`` on a real 2-worker Dask cluster,
and the same bodies are posted to the FastAPI app in-process. Expected: for every row, the
status the API answers; for a routed row, each ranked route's energies (predictive and
full), tractive energy, TTT, distance, flags, feasibility, additive estimates, the summary
percentages, the snap distances and the geometry, equal to the API's to its rounding; for a
bad row, the API's field (``loc`` without ``body``) and message.
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pyarrow.parquet as pq
import pytest
import shapely
from fastapi.testclient import TestClient

from app.batch import read_pairs, run_batch
from app.batch.route import ROUTE_FIELDS, Job
from app.main import create_app
from app.settings import Settings


@pytest.fixture(scope="module")
def api(andorra):
    # No time budget: a batch row has none, and the first request of a fresh install
    # compiles the weight kernels (numba) while the Dask workers do the same.
    app = create_app(Settings(request_timeout_s=3600))
    app.state.regions = {"andorra": andorra}
    with TestClient(app) as c:
        yield c


def _body(row: dict) -> dict:
    """The JSON body a client would post for a CSV row (numbers as numbers where they are)."""

    def num(text: str):
        try:
            return float(text)
        except ValueError:
            return text  # posted as a string: the API refuses it, naming the field

    body = {"region": "andorra", "origin": {}, "destination": {}}
    for end in ("origin", "destination"):
        for axis in ("lat", "lon"):
            if row[f"{end}_{axis}"]:
                body[end][axis] = num(row[f"{end}_{axis}"])
    for name in ("vehicle", "signals"):
        if row.get(name):
            body[name] = row[name]
    for name in ("k", "p_red", "max_accel", "soc_start_pct"):
        if row.get(name):
            body[name] = int(row[name]) if name == "k" else float(row[name])
    return body


def test_rows_equal_post_route(client, job, api, pairs_csv, pair_rows, tmp_path):
    out = tmp_path / "results.parquet"
    job = Job(job.region, cache_dir=job.cache_dir, data_dir=job.data_dir, geometry=True)
    with ThreadPoolExecutor(1) as pool:  # the workers route while this process asks the API
        batch = pool.submit(run_batch, pairs_csv, out, job, client, chunk_rows=4,
                            progress=False)  # fmt: skip
        # json.dumps writes NaN as the bare token a JSON client may send (httpx refuses)
        answers = [api.post("/route", content=json.dumps(_body(row)),
                            headers={"content-type": "application/json"})
                   for row in pair_rows]  # fmt: skip
        stats = batch.result()
    assert stats.total == stats.written == len(pair_rows)
    got = {str(r["id"]): r for r in pq.read_table(out).to_pylist()}
    assert list(got) == [str(r["id"]) for r in pair_rows]  # one row per id, in input order
    routed = 0
    for row, resp in zip(pair_rows, answers, strict=True):
        b = got[str(row["id"])]
        assert b["status"] == resp.status_code, (row, resp.json())
        if resp.status_code != 200:
            detail = resp.json()["detail"]
            assert b["error_field"] == ",".join(".".join(map(str, d["loc"][1:])) for d in detail)
            assert b["error"] == "; ".join(d["msg"] for d in detail)
            assert b["n_routes"] == 0 and b["energy_kwh"] is None
            continue
        routed += 1
        a = resp.json()
        assert b["error"] == "" and b["error_field"] == ""
        assert (b["region"], b["vehicle"], b["signals"]) == (a["region"], a["vehicle"],
                                                             a["signals"])  # fmt: skip
        assert b["k"] == _body(row).get("k", 3)
        assert b["n_routes"] == len(a["routes"])
        for name in ("eco_saving_pct", "time_penalty_pct", "eco_fastest_shared_pct"):
            assert b[name] == a[name], name
        assert b["origin_snap_m"] == a["snap"]["origin"]["distance_m"]
        assert b["destination_snap_m"] == a["snap"]["destination"]["distance_m"]
        for name in ROUTE_FIELDS:
            assert b[name] == [r.get(name) for r in a["routes"]], name
        for wkt, r in zip(b["geometry"], a["routes"], strict=True):
            line = shapely.get_coordinates(shapely.from_wkt(wkt))
            np.testing.assert_allclose(line, r["geometry"]["coordinates"], atol=1.01e-6, rtol=0)
    assert routed >= 15  # of the 16 good pairs (and "same-point" is refused by both)
    assert stats.routed == routed and stats.errors == len(pair_rows) - routed


def test_cli_defaults_fill_empty_cells(client, job, pairs_csv, pair_rows, tmp_path):
    """The command line's --k/--vehicle apply where a row's cell is empty, and only there."""
    out = tmp_path / "results.csv"
    job = Job(job.region, cache_dir=job.cache_dir, data_dir=job.data_dir,
              defaults={"k": 1, "vehicle": "bolt-2017"})  # fmt: skip
    rows = pair_rows[:6]
    table = read_pairs(pairs_csv)
    run_batch(table.slice(0, 6), out, job, client, progress=False)
    import pandas as pd

    got = pd.read_csv(out)
    for row, (_, b) in zip(rows, got.iterrows(), strict=True):
        assert b["k"] == (int(row["k"]) if row["k"] else 1)
        assert b["vehicle"] == (row["vehicle"] or "bolt-2017")
        assert b["n_routes"] <= b["k"]
        assert math.isfinite(b["eco_saving_pct"])

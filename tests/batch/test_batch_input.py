"""Bad input to ``ecoroute batch``: one clear line and a non-zero exit, or a per-row error.

Whole-file faults (missing columns, repeated or missing ids, a truncated Parquet file, an
unreachable scheduler, an output that is not a results file) end the command with exit 2
and one ``ecoroute batch: ...`` line naming the problem, no traceback, and no results file
written or changed. Per-row faults (NaN, out-of-region points, an unknown vehicle) are in
tests/batch/test_batch_api.py, row by row against the API's answers.
"""

from __future__ import annotations

import socket

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from app.cli import main


def _batch(capsys, *args: str) -> tuple[int, str]:
    code = main(["batch", *args])
    err = capsys.readouterr().err
    return code, err


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if not ln.startswith("ecoroute batch: warning:")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("ecoroute batch: ")
    return lines[0]


@pytest.fixture()
def out(tmp_path):
    return tmp_path / "results.parquet"


def test_missing_columns(capsys, write_csv, tmp_path, out, graph_cache):
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("id,origin_lat,origin_lon,destination_lat\n1,42.5,1.52,42.54\n")
    code, err = _batch(capsys, "andorra", str(pairs), "--out", str(out))
    assert code == 2
    assert "missing column(s) destination_lon" in _one_line(err)
    assert not out.exists()


def test_repeated_and_missing_ids(capsys, write_csv, pair_rows, tmp_path, out):
    pairs = tmp_path / "pairs.csv"
    write_csv(pairs, [pair_rows[0], pair_rows[1], pair_rows[0], pair_rows[1], pair_rows[2]])
    code, err = _batch(capsys, "andorra", str(pairs), "--out", str(out))
    assert code == 2
    assert "2 id(s) repeated (0, 1)" in _one_line(err)
    write_csv(pairs, [pair_rows[0], {**pair_rows[1], "id": ""}])
    code, err = _batch(capsys, "andorra", str(pairs), "--out", str(out))
    assert code == 2
    assert "row 2 has no id" in _one_line(err)
    assert not out.exists()


def test_truncated_parquet(capsys, tmp_path, out):
    pairs = tmp_path / "pairs.parquet"
    table = pa.table({"id": list(range(200)), "origin_lat": [42.5] * 200,
                      "origin_lon": [1.52] * 200, "destination_lat": [42.54] * 200,
                      "destination_lon": [1.59] * 200})  # fmt: skip
    pq.write_table(table, pairs)
    data = pairs.read_bytes()
    pairs.write_bytes(data[: len(data) // 2])  # a copy cut off half way
    code, err = _batch(capsys, "andorra", str(pairs), "--out", str(out))
    assert code == 2
    assert "not a readable Parquet file" in _one_line(err)
    assert not out.exists()


def test_unreachable_scheduler(capsys, pairs_csv, graph_cache, out):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code, err = _batch(capsys, "andorra", str(pairs_csv), "--out", str(out), "--cache-dir",
                       str(graph_cache), "--scheduler", f"tcp://127.0.0.1:{port}",
                       "--connect-timeout", "1")  # fmt: skip
    assert code == 2
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in _one_line(err)
    assert not out.exists()


def test_output_that_is_not_results(capsys, cluster, pairs_csv, graph_cache, out):
    out.write_bytes(b"PAR1 not really")
    code, err = _batch(capsys, "andorra", str(pairs_csv), "--out", str(out), "--cache-dir",
                       str(graph_cache), "--scheduler", cluster.scheduler_address)  # fmt: skip
    assert code == 2
    assert "exists but is not a readable results file" in _one_line(err)
    assert out.read_bytes() == b"PAR1 not really"  # left as it was


def test_unknown_region(capsys, pairs_csv, out):
    code, err = _batch(capsys, "atlantis", str(pairs_csv), "--out", str(out))
    assert code == 2
    assert "atlantis" in _one_line(err)


def test_resume_with_other_columns_is_refused(tmp_path):
    """Results written with --geometry are not resumed without it (nor the reverse)."""
    from app.batch.results import Results, ResultsError

    out = tmp_path / "results.parquet"
    with_geometry = Results(out, pa.int64(), geometry=True)
    with_geometry.add([{"id": 1, "status": 422, "error": "Field required",
                        "error_field": "origin.lat", "n_routes": 0}])  # fmt: skip
    assert with_geometry.finish(pa.array([1])) == 1
    assert Results(out, pa.int64(), geometry=True).done_ids().to_pylist() == [1]
    with pytest.raises(ResultsError, match=r"--geometry differs"):
        Results(out, pa.int64(), geometry=False).done_ids()


@pytest.mark.parametrize("name", ["results.parquet", "results.csv"])
def test_final_merge_in_windows_keeps_the_pairs_order(tmp_path, monkeypatch, name):
    """The merge writes a few rows at a time from parts finished out of order, a previous
    results file and a repeated id (a kill after the merge, before the parts' removal):
    the file holds each id once, in the pairs' order, the previous rows kept."""
    from app.batch import results as R

    monkeypatch.setattr(R, "MERGE_ROWS", 3)
    monkeypatch.setattr(R, "MERGE_SOURCES", 2)
    out = tmp_path / name

    def row(i):
        return {"id": i, "status": 200, "error": "", "error_field": "", "n_routes": 1,
                "energy_kwh": [0.1 * i], "eco": [True]}  # fmt: skip

    first = R.Results(out, pa.int64(), geometry=False)
    first.add([row(i) for i in (4, 0)])
    assert first.finish(pa.array([0, 4])) == 2  # an earlier run's file: 0, 4
    res = R.Results(out, pa.int64(), geometry=False)
    for chunk in ([9, 7], [1, 8, 2], [6, 3], [5, 4]):  # 4 again: already in the file
        res.add([row(i) for i in chunk])
        res.flush()
    order = pa.array(list(range(10)))
    assert res.finish(order) == 10
    table = pq.read_table(out) if name.endswith("parquet") else R._read_csv(out, res.schema)
    assert table.column("id").to_pylist() == list(range(10))
    assert table.column("energy_kwh").to_pylist() == [[0.1 * i] for i in range(10)]
    assert not R.parts_dir(out).exists()

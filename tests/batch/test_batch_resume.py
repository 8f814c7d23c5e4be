"""A killed run resumes where it stopped, and the output is never half-written.

A real ``ecoroute batch`` process, on the test cluster's scheduler, is killed with SIGKILL
once it has written its first parts; the same command run again skips the ids those parts
hold (their count is its ``skipped``), routes the rest, and writes one file equal, row for
row, to an uninterrupted run's. Nothing that is not whole is left where a reader looks.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq

from app.batch import read_pairs, run_batch
from app.batch.results import parts_dir
from app.cli import main


def _rows(path) -> list[dict]:
    return pq.read_table(path).to_pylist()


def test_killed_run_resumes_to_the_same_results(client, cluster, job, pairs_csv, graph_cache,
                                                tmp_path):  # fmt: skip
    ref = tmp_path / "ref.parquet"
    run_batch(pairs_csv, ref, job, client, chunk_rows=2, progress=False)

    out = tmp_path / "killed.parquet"
    cmd = [sys.executable, "-m", "app.cli", "batch", "andorra", str(pairs_csv), "--out", str(out),
           "--scheduler", cluster.scheduler_address, "--cache-dir", str(graph_cache),
           "--chunk-rows", "1", "--flush-rows", "1", "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)  # fmt: skip
    parts = parts_dir(out)
    deadline = time.monotonic() + 60
    try:
        while len(list(parts.glob("part-*.parquet"))) < 3 and proc.poll() is None:
            assert time.monotonic() < deadline, "no part written within 60 s"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    assert not out.exists()  # the final file is written only at the end
    written = [r for p in sorted(parts.glob("part-*.parquet")) for r in _rows(p)]
    assert len(written) >= 3  # every part there is whole (readable)

    stats = run_batch(pairs_csv, out, job, client, progress=False)
    assert stats.skipped == len(written)
    assert stats.routed + stats.errors == stats.total - len(written)
    assert not parts.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert _rows(out) == _rows(ref)


def test_rerun_adds_only_new_ids(client, job, pairs_csv, graph_cache, tmp_path, capsys):
    """A finished output grown by a longer pairs file: old rows kept, new ones routed
    (pairs in Parquet, results in CSV)."""
    table = read_pairs(pairs_csv)
    short, long = tmp_path / "short.parquet", tmp_path / "long.parquet"
    pq.write_table(table.slice(0, 5), short)
    pq.write_table(table.slice(0, 8), long)
    out = tmp_path / "results.csv"
    first = run_batch(short, out, job, client, progress=False)
    assert (first.skipped, first.written) == (0, 5)
    before = out.read_text().splitlines()
    again = run_batch(long, out, job, client, progress=False)
    assert (again.skipped, again.routed + again.errors, again.written) == (5, 3, 8)
    after = out.read_text().splitlines()
    assert after[: len(before)] == before  # the old rows, unchanged, in input order
    # Nothing left to route: the command does not even reach for a scheduler (none is
    # listening at port 9) and leaves the file as it is.
    code = main(["batch", "andorra", str(long), "--out", str(out), "--cache-dir",
                 str(graph_cache), "--scheduler", "tcp://127.0.0.1:9"])  # fmt: skip
    assert code == 0
    assert "8 rows: 8 already done, 0 routed" in capsys.readouterr().out
    assert out.read_text().splitlines() == after

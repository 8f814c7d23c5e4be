"""A batch run on Dask distributed: the pairs cut into chunks of rows, a bounded number of
chunks in flight, finished rows journaled as they come (:mod:`app.batch.results`).
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc

from app.batch.pairs import chunks, read_pairs
from app.batch.results import Results
from app.batch.route import Job, error_row, route_chunk, warm

CHUNK_ROWS = 16
"""Rows per task: enough that a task's overhead (~1 ms of scheduling and transfer) is
small beside its routing (~10-30 ms a row on Andorra), few enough that the workers stay
evenly loaded and a failed task costs few rows."""
IN_FLIGHT_PER_THREAD = 4
"""Tasks queued per worker thread: each worker has the next ones when it finishes one."""
FLUSH_ROWS = 2000
FLUSH_S = 30.0
"""A part is written every FLUSH_ROWS rows or FLUSH_S seconds: what a kill can lose."""


class BatchError(RuntimeError):
    """A run that cannot start or go on (the message is the one line to print)."""


class BatchInterrupted(BatchError):
    """Stopped by the user; the rows finished so far are written (resumable)."""


@dataclass
class BatchStats:
    total: int = 0
    """Rows of the pairs file."""
    skipped: int = 0
    """Of them, already in the output (resumed)."""
    routed: int = 0
    errors: int = 0
    """Rows written with an error this run."""
    statuses: Counter = field(default_factory=Counter)
    seconds: float = 0.0
    written: int = 0
    """Rows of the final file."""

    @property
    def rows_per_s(self) -> float:
        done = self.routed + self.errors
        return done / self.seconds if self.seconds > 0 else 0.0


@contextmanager
def dask_client(scheduler: str | None = None, *, workers: int = 2,
                timeout_s: float = 10.0) -> Iterator[Any]:  # fmt: skip
    """A client of the scheduler at ``scheduler``, or of a new local cluster of
    ``workers`` processes (one thread each: the routing holds the GIL most of a row)."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=timeout_s)
        except (OSError, TimeoutError, ValueError) as exc:
            msg = f"cannot reach the Dask scheduler at {scheduler}: {exc}"
            raise BatchError(msg) from exc
        try:
            try:
                client.wait_for_workers(1, timeout=timeout_s)
            except (OSError, TimeoutError) as exc:
                msg = f"the Dask scheduler at {scheduler} has no worker ({timeout_s:g} s waited)"
                raise BatchError(msg) from exc
            yield client
        finally:
            client.close()
        return
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)  # fmt: skip
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def run_batch(
    pairs: str | Path | pa.Table,
    out: str | Path,
    job: Job,
    client: Any,
    *,
    chunk_rows: int = CHUNK_ROWS,
    flush_rows: int = FLUSH_ROWS,
    flush_s: float = FLUSH_S,
    progress: bool | None = None,
) -> BatchStats:
    """Route every row of ``pairs`` whose id is not yet in ``out`` on ``client``'s workers
    and write ``out`` (:mod:`app.batch.results`).

    Parameters
    ----------
    pairs
        CSV or Parquet file of pairs, or the table :func:`~app.batch.pairs.read_pairs`
        made of one.
    out
        Results file: Parquet, or CSV when its name ends in ``.csv``.
    job
        Region, option defaults and geometry flag shared by every task.
    client
        A ``distributed.Client`` (unused, and may be None, when every id is done).
    chunk_rows
        Rows per task.
    flush_rows, flush_s
        Write a part every so many rows or seconds.
    progress
        Show a progress bar (None: when stderr is a terminal).

    Raises
    ------
    PairsError, ResultsError, BatchError
        What makes the run impossible (one line each); a row's own error is a result row.
    """
    from distributed import as_completed
    from tqdm import tqdm

    t0 = time.perf_counter()
    table = pairs if isinstance(pairs, pa.Table) else read_pairs(pairs)
    results = Results(out, table.schema.field("id").type, geometry=job.geometry)
    order = table.column("id")
    done = results.done_ids()
    stats = BatchStats(total=table.num_rows)
    if len(done):
        table = table.filter(pc.invert(pc.is_in(table.column("id"), value_set=done)))
    stats.skipped = stats.total - table.num_rows
    if table.num_rows:
        _warm(client, job)
    n_threads = max(1, sum(client.nthreads().values())) if table.num_rows else 1
    todo = chunks(table, max(1, chunk_rows))
    bar = tqdm(total=stats.total, initial=stats.skipped, unit="pair", desc=job.region,
               smoothing=0.1, disable=(not progress) if progress is not None else None,
               dynamic_ncols=True)  # fmt: skip
    ids_of: dict[Any, list] = {}
    last_flush = time.monotonic()

    def submit(ac=None) -> bool:
        rows = next(todo, None)
        if rows is None:
            return False
        fut = client.submit(route_chunk, rows, job, pure=False)
        ids_of[fut] = [r["id"] for r in rows]
        if ac is not None:
            ac.add(fut)
        return True

    try:
        for _ in range(IN_FLIGHT_PER_THREAD * n_threads):
            if not submit():
                break
        ac = as_completed(list(ids_of)) if ids_of else []  # none: no client may be given
        for fut in ac:
            ids = ids_of.pop(fut)
            try:
                rows = fut.result()
            except Exception as exc:  # the task itself failed (its worker died): its rows
                msg = f"worker failed: {type(exc).__name__}: {exc}"
                rows = [error_row(i, 500, "", msg) for i in ids]
            fut.release()
            results.add(rows)
            for r in rows:
                stats.statuses[r["status"]] += 1
            n_err = sum(r["status"] != 200 for r in rows)
            stats.errors += n_err
            stats.routed += len(rows) - n_err
            bar.update(len(rows))
            if stats.errors:
                bar.set_postfix_str(f"{stats.errors} errors", refresh=False)
            submit(ac)
            if results.pending >= flush_rows or time.monotonic() - last_flush >= flush_s:
                results.flush()
                last_flush = time.monotonic()
    except KeyboardInterrupt as exc:
        for fut in ids_of:
            fut.cancel()
        results.flush()
        bar.close()
        written = stats.skipped + stats.routed + stats.errors
        msg = (f"interrupted: {written} of {stats.total} rows are written (in "
               f"{results.parts}); run the same command again to resume")  # fmt: skip
        raise BatchInterrupted(msg) from exc
    finally:
        bar.close()
    stats.written = results.finish(order)
    stats.seconds = time.perf_counter() - t0
    return stats


def remaining(table: pa.Table, out: str | Path, *, geometry: bool) -> int:
    """How many of the table's ids are not yet in ``out`` (its parts included)."""
    done = Results(out, table.schema.field("id").type, geometry=geometry).done_ids()
    return table.num_rows - (pc.sum(pc.is_in(table.column("id"), value_set=done)).as_py() or 0)


def _warm(client: Any, job: Job) -> None:
    """Every worker loads the region now; a worker that cannot is the run's error."""
    try:
        client.run(warm, job)
    except Exception as exc:
        msg = f"a worker could not load region {job.region!r}: {type(exc).__name__}: {exc}"
        raise BatchError(msg) from exc


def summary_line(stats: BatchStats, out: str | Path) -> str:
    """What the run did, in one line."""
    codes = ", ".join(f"{code}: {n}" for code, n in sorted(stats.statuses.items()) if code != 200)
    errors = f"{stats.errors} errors ({codes})" if stats.errors else "0 errors"
    return (f"{stats.total} rows: {stats.skipped} already done, {stats.routed} routed, {errors} "
            f"in {stats.seconds:.1f} s ({stats.rows_per_s:.1f} rows/s); {stats.written} rows "
            f"in {out}")  # fmt: skip

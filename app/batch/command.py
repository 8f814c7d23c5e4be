"""``ecoroute batch REGION PAIRS --out RESULTS``: the sub-command's arguments and run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(sub, add_dirs) -> None:
    """Register ``batch`` on the ``ecoroute`` sub-parsers (``add_dirs``: the shared
    ``--data-dir/--cache-dir/--regions-file`` options)."""
    p = sub.add_parser(
        "batch",
        help="route a CSV or Parquet file of origin/destination pairs on Dask (docs/batch.md)",
        description="One result row per pair id; ids already in RESULTS are skipped (resume).",
    )
    p.add_argument("region", metavar="REGION", help="region to route on (built first if needed)")
    p.add_argument("pairs", metavar="PAIRS", help="CSV or Parquet file of pairs")
    p.add_argument("--out", required=True, metavar="RESULTS",
                   help="results file: Parquet, or CSV when the name ends in .csv")  # fmt: skip
    p.add_argument("--geometry", action="store_true", help="add each route's line (WKT)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler to run on (default: a local cluster)")  # fmt: skip
    p.add_argument("--workers", type=int, default=2,
                   help="worker processes of the local cluster (default 2)")  # fmt: skip
    p.add_argument("--chunk-rows", type=int, default=None, help="rows per task (default 16)")
    p.add_argument("--flush-rows", type=int, default=None,
                   help="rows per part written: what a kill may lose (default 2000)")  # fmt: skip
    p.add_argument("--connect-timeout", type=float, default=10.0,
                   help="seconds to reach the scheduler and a worker (default 10)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    group = p.add_argument_group("defaults for the rows' empty option cells (as POST /route)")
    group.add_argument("--vehicle", help="catalogue vehicle (default leaf-2013)")
    group.add_argument("--k", type=int, help="most routes per pair (default 3)")
    group.add_argument("--signals", help="red, green or expected (default expected)")
    group.add_argument("--p-red", type=float, help="probability a signal is red (default 0.5)")
    group.add_argument("--max-accel", type=float, help="driver's largest acceleration, m/s²")
    group.add_argument(
        "--soc-start-pct",
        type=float,
        help="state of charge at the start, %% (default: no battery figures)",
    )
    group.add_argument("--soc-reserve-pct", type=float, help="least SoC to be reachable, %% (10)")
    add_dirs(p)
    p.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    from app.batch.pairs import OPTION_COLUMNS, PairsError, read_pairs, unused_columns
    from app.batch.results import ResultsError
    from app.batch.route import Job
    from app.batch.run import (
        BatchError,
        BatchInterrupted,
        dask_client,
        remaining,
        run_batch,
        summary_line,
    )
    from app.cli import _load, _print_warnings, _settings
    from app.graph.cache import CacheError

    def fail(msg: str, code: int = 2) -> int:
        print(f"ecoroute batch: {msg}", file=sys.stderr)
        return code

    settings = _settings(args)
    if Path(args.out).resolve() == Path(args.pairs).resolve():
        return fail(f"--out {args.out} is the pairs file itself")
    if args.workers < 1:
        return fail(f"--workers must be at least 1, got {args.workers}")
    try:
        table = read_pairs(args.pairs)  # the file's own errors before a cluster starts
        unused = unused_columns(args.pairs)
    except PairsError as exc:
        return fail(str(exc))
    if unused:
        print(f"ecoroute batch: warning: column(s) not read: {', '.join(unused)} "
              f"(options: {', '.join(OPTION_COLUMNS)})", file=sys.stderr)  # fmt: skip
    try:  # built here, once, with a progress bar; each worker then maps the cache
        region = _load(args.region, settings)
    except (KeyError, ValueError, OSError, CacheError) as exc:
        return fail(str(exc.args[0] if exc.args else exc))
    _print_warnings("batch", region)
    defaults = {name: getattr(args, name) for name in OPTION_COLUMNS
                if getattr(args, name, None) is not None}  # fmt: skip
    job = Job(
        region=args.region,
        # Only what the command line gave: a worker of a real cluster finds the rest in
        # its own environment (its ECOROUTE_CACHE_DIR), as a local worker inherits ours.
        cache_dir=args.cache_dir,
        data_dir=args.data_dir,
        regions_file=args.regions_file,
        defaults=defaults,
        geometry=args.geometry,
    )
    options = {name: getattr(args, name) for name in ("chunk_rows", "flush_rows")
               if getattr(args, name)}  # fmt: skip
    progress = False if args.no_progress else None
    try:
        if not remaining(table, args.out, geometry=args.geometry):  # no cluster to start
            stats = run_batch(table, args.out, job, None, progress=progress)
        else:
            with dask_client(args.scheduler, workers=args.workers,
                             timeout_s=args.connect_timeout) as client:  # fmt: skip
                stats = run_batch(table, args.out, job, client, progress=progress, **options)
    except BatchInterrupted as exc:
        return fail(str(exc), 130)
    except (PairsError, ResultsError, BatchError) as exc:
        return fail(str(exc))
    except OSError as exc:  # the results' folder not writable, the disk full
        return fail(f"cannot write {args.out}: {exc}")
    print(f"{args.region}: {summary_line(stats, args.out)}")
    return 0

"""Batch routing: a file of origin/destination pairs routed on Dask distributed.

``ecoroute batch REGION PAIRS --out RESULTS`` (:mod:`app.batch.command`), or from Python::

    from app.batch import Job, dask_client, run_batch

    with dask_client(workers=2) as client:
        stats = run_batch("pairs.csv", "results.parquet", Job("andorra"), client)

One row is one ``POST /route`` request (:mod:`app.batch.route`); the output is written
so that a killed run resumes (:mod:`app.batch.results`). See docs/batch.md.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOMES = {"PairsError": "pairs", "read_pairs": "pairs", "ResultsError": "results",
          "Job": "route", "BatchError": "run", "BatchStats": "run", "dask_client": "run",
          "run_batch": "run"}  # fmt: skip
__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    # Imported on first use: `ecoroute --help` and the other sub-commands do not load
    # pyarrow and distributed.
    if name in _HOMES:
        return getattr(importlib.import_module(f"app.batch.{_HOMES[name]}"), name)
    raise AttributeError(name)

"""Result rows on disk: a journal of part files while a run goes on, one file at its end.

While a run goes on, finished rows are written to ``RESULTS.parts/part-NNNNNN.parquet``,
each to a temporary name first and then renamed (``os.replace``): a part is there whole
or not at all, so a killed run leaves only whole parts, and the next run with the same
``--out`` skips their ids. At the end, the previous ``RESULTS`` (if any), and every part
are written, in the pairs file's order and a window of rows at a time (memory bounded
whatever the run's length), to a temporary file renamed to ``RESULTS``, and the parts are
removed. ``RESULTS`` is Parquet, or CSV when its name ends in ``.csv``
(per-route lists as JSON arrays there).
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pyarrow as pa
import pyarrow.parquet as pq

from app.batch.route import ROUTE_FIELDS

PART_PREFIX = "part-"
TMP_SUFFIX = ".tmp"
_FLOAT_LISTS = ("energy_kwh", "energy_full_kwh", "tractive_kwh", "ttt_s", "distance_m",
                "limited_s", "additive_energy_kwh", "additive_ttt_s", "soc_arrival_pct",
                "soc_min_pct", "regen_lost_kwh")  # fmt: skip
_BOOL_LISTS = ("eco", "fastest", "pareto", "feasible", "reachable")


class ResultsError(ValueError):
    """An output that cannot be resumed or written (the message is the one line to print)."""


def schema(id_type: pa.DataType, *, geometry: bool) -> pa.Schema:
    """The result table's columns (docs/batch.md describes each)."""
    fields = [
        ("id", id_type),
        ("status", pa.int16()),
        ("error", pa.string()),
        ("error_field", pa.string()),
        ("region", pa.string()),
        ("vehicle", pa.string()),
        ("signals", pa.string()),
        ("k", pa.int8()),
        ("n_routes", pa.int8()),
        ("eco_saving_pct", pa.float64()),
        ("time_penalty_pct", pa.float64()),
        ("eco_fastest_shared_pct", pa.float64()),
        ("origin_snap_m", pa.float64()),
        ("destination_snap_m", pa.float64()),
    ]
    for name in ROUTE_FIELDS:
        kind = pa.float64() if name in _FLOAT_LISTS else pa.bool_() if name in _BOOL_LISTS else (
            pa.string())  # fmt: skip
        fields.append((name, pa.list_(kind)))
    if geometry:
        fields.append(("geometry", pa.list_(pa.string())))
    return pa.schema(fields)


def is_csv(path: Path) -> bool:
    return path.name.lower().endswith(".csv")


def parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


class Results:
    """The output of one run: its finished ids, its journal of parts, the final file."""

    def __init__(self, out: str | Path, id_type: pa.DataType, *, geometry: bool) -> None:
        self.out = Path(out)
        self.parts = parts_dir(self.out)
        self.schema = schema(id_type, geometry=geometry)
        self._id_type = id_type
        self._pending: list[dict[str, Any]] = []

    # ------------------------------------------------------------------ resume
    def done_ids(self) -> pa.Array:
        """The ids already written: in the final file of an earlier run and in the parts
        of an unfinished one (each checked to have this run's columns first)."""
        ids = []
        if self.out.exists():
            if is_csv(self.out):
                ids.append(self._read_final().column("id"))
            else:
                ids.append(self._read_ids(self.out, final=True))
        ids += [self._read_ids(p) for p in self._part_paths()]
        if not ids:
            return pa.array([], type=self._id_type)
        return pa.chunked_array(ids, type=self._id_type).combine_chunks()

    def _part_paths(self) -> list[Path]:
        return sorted(self.parts.glob(f"{PART_PREFIX}*.parquet")) if self.parts.is_dir() else []

    def _read_ids(self, path: Path, *, final: bool = False) -> pa.ChunkedArray:
        try:
            names = pq.read_schema(path).names
            self._check_columns(names, path)
            ids = pq.read_table(path, columns=["id"]).column("id")
            return ids.cast(self._id_type)
        except (pa.ArrowException, OSError) as exc:
            raise self._unreadable(path, exc, final=final) from exc

    def _unreadable(self, path: Path, exc: Exception, *, final: bool) -> ResultsError:
        if final:
            return ResultsError(f"{path}: exists but is not a readable results file ({exc}); "
                                "move it away or give another --out")  # fmt: skip
        # never written by us: a part is renamed into place only when whole
        return ResultsError(f"{path}: unreadable part ({exc}); remove it to route its rows again")

    def _read_parts(self) -> list[pa.Table]:
        out = []
        for p in self._part_paths():
            try:
                out.append(self._conform(pq.read_table(p), p))
            except pa.ArrowException as exc:
                raise self._unreadable(p, exc, final=False) from exc
        return out

    def _read_final(self) -> pa.Table:
        try:
            table = _read_csv(self.out, self.schema) if is_csv(self.out) else pq.read_table(
                self.out)  # fmt: skip
        except (pa.ArrowException, ValueError, OSError) as exc:
            raise self._unreadable(self.out, exc, final=True) from exc
        return self._conform(table, self.out)

    def _check_columns(self, names: list[str], path: Path) -> None:
        if set(names) != set(self.schema.names):
            extra = set(names) ^ set(self.schema.names)
            hint = " (--geometry differs)" if extra == {"geometry"} else ""
            msg = (f"{path}: its columns differ from this run's{hint}: "
                   f"{', '.join(sorted(extra))}; give another --out")  # fmt: skip
            raise ResultsError(msg)

    def _conform(self, table: pa.Table, path: Path) -> pa.Table:
        self._check_columns(table.column_names, path)
        try:
            return table.select(self.schema.names).cast(self.schema)
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as exc:
            msg = f"{path}: its ids or columns do not match this pairs file ({exc})"
            raise ResultsError(msg) from exc

    # ------------------------------------------------------------------ writing
    def add(self, rows: list[dict[str, Any]]) -> None:
        self._pending.extend(rows)

    @property
    def pending(self) -> int:
        return len(self._pending)

    def flush(self) -> int:
        """Write the rows added since the last flush as one part (atomically); their count."""
        if not self._pending:
            return 0
        self.parts.mkdir(parents=True, exist_ok=True)
        table = pa.Table.from_pylist(self._pending, schema=self.schema)
        seq = 1 + max((int(p.stem.removeprefix(PART_PREFIX)) for p in self._part_paths()),
                      default=0)  # fmt: skip
        path = self.parts / f"{PART_PREFIX}{seq:06d}.parquet"
        _atomic(path, lambda tmp: pq.write_table(table, tmp))
        n = len(self._pending)
        self._pending = []
        return n

    def finish(self, order: pa.Array) -> int:
        """Write ``RESULTS`` from the previous one and every part, in the order of the ids
        ``order`` (the pairs file's; others after), then remove the parts; its row count.

        Bounded in memory: the ids of every source are read first, then the rows are
        written :data:`MERGE_ROWS` at a time, each window read from the sources that hold
        its rows (a day of trips with geometry is gigabytes; the ids are 8 bytes a row)."""
        self.flush()
        sources = self._sources()
        if sources and not any(kind == "part" for kind, *_ in sources):
            return sum(len(ids) for *_, ids in sources)  # nothing new: the file stays
        src, row = _merge_order([ids for *_, ids in sources], order)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        reader = _SourceReader(sources, self)

        def windows():
            for lo in range(0, src.size, MERGE_ROWS):
                yield reader.take(src[lo : lo + MERGE_ROWS], row[lo : lo + MERGE_ROWS])

        if is_csv(self.out):
            _atomic(self.out, lambda tmp: _write_csv(windows(), tmp, self.schema))
        else:
            _atomic(self.out, lambda tmp: _write_parquet(windows(), tmp, self.schema))
        shutil.rmtree(self.parts, ignore_errors=True)
        return int(src.size)

    def _sources(self) -> list[tuple[str, Any, pa.Array]]:
        """(kind, where, ids): the previous final file (by row group if Parquet, whole if
        CSV), then the parts in their order."""
        out: list[tuple[str, Any, pa.Array]] = []
        if self.out.exists():
            if is_csv(self.out):
                table = self._read_final()
                out.append(("table", table, table.column("id").combine_chunks()))
            else:
                self._read_ids(self.out, final=True)  # its columns checked, or a clear error
                f = pq.ParquetFile(self.out)
                for g in range(f.num_row_groups):
                    ids = f.read_row_group(g, columns=["id"]).column("id")
                    out.append(("group", g, ids.cast(self._id_type).combine_chunks()))
        for p in self._part_paths():
            out.append(("part", p, self._read_ids(p).combine_chunks()))
        return out

    def _read_source(self, kind: str, where: Any) -> pa.Table:
        if kind == "table":
            return where
        path = self.out if kind == "group" else where
        try:
            if kind == "group":
                return self._conform(pq.ParquetFile(path).read_row_group(where), path)
            return self._conform(pq.read_table(path), path)
        except pa.ArrowException as exc:
            raise self._unreadable(path, exc, final=kind == "group") from exc


MERGE_ROWS = 10_000
"""Rows the final merge holds at a time (a row with geometry: ~15 kB on Andorra)."""
MERGE_SOURCES = 8
"""Sources (parts, row groups) the merge keeps read: parts come nearly in the pairs'
order, so a window reads few of them."""


def _merge_order(ids: list[pa.Array], order: pa.Array) -> tuple[np.ndarray, np.ndarray]:
    """(source, row) of every output row: in the order of ``order``'s ids (rows of other
    ids last, in source order), each id once (its first source: a part that a kill left
    beside the finished file it was already merged into)."""
    import pyarrow.compute as pc

    sizes = [len(a) for a in ids]
    if not sum(sizes):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    src = np.repeat(np.arange(len(ids)), sizes)
    row = np.concatenate([np.arange(n) for n in sizes])
    all_ids = pa.chunked_array(ids).combine_chunks()
    pos = pc.index_in(all_ids, value_set=order).to_numpy(zero_copy_only=False)
    pos = np.where(np.isnan(pos.astype(float)), len(order), pos).astype(np.int64)
    _, first = np.unique(all_ids.to_numpy(zero_copy_only=False), return_index=True)
    keep = np.sort(first)
    keep = keep[np.argsort(pos[keep], kind="stable")]
    return src[keep], row[keep]


class _SourceReader:
    """The rows of a window, from the sources that hold them (the last few kept read)."""

    def __init__(self, sources: list, results: Results) -> None:
        self.sources = sources
        self.results = results
        self.cache: dict[int, pa.Table] = {}

    def _table(self, i: int) -> pa.Table:
        if i not in self.cache:
            if len(self.cache) >= MERGE_SOURCES:
                self.cache.pop(next(iter(self.cache)))
            kind, where, _ = self.sources[i]
            self.cache[i] = self.results._read_source(kind, where)
        return self.cache[i]

    def take(self, src: np.ndarray, row: np.ndarray) -> pa.Table:
        """Rows ``row[j]`` of sources ``src[j]``, in that order."""
        pieces, at = [], []
        for i in np.unique(src):
            sel = np.flatnonzero(src == i)
            pieces.append(self._table(int(i)).take(pa.array(row[sel])))
            at.append(sel)
        table = pa.concat_tables(pieces)
        back = np.empty(src.size, dtype=np.int64)
        back[np.concatenate(at)] = np.arange(src.size)
        return table.take(pa.array(back))


def _write_parquet(windows, path: Path, schema: pa.Schema) -> None:
    with pq.ParquetWriter(path, schema) as w:
        for table in windows:
            w.write_table(table)  # a row group per window, which a later resume reads so


def _atomic(path: Path, write) -> None:
    """``write(tmp)`` then rename ``tmp`` to ``path``: the path is whole or absent."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}{TMP_SUFFIX}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _write_csv(windows, path: Path, schema: pa.Schema) -> None:
    import pyarrow.csv as pcsv

    text = pa.schema([pa.field(f.name, pa.string()) if pa.types.is_list(f.type) else f
                      for f in schema])  # fmt: skip
    with pcsv.CSVWriter(path, text) as w:
        for table in windows:
            cols = {}
            for name in text.names:
                col = table.column(name)
                if pa.types.is_list(col.type):
                    col = pa.array([None if v is None else orjson.dumps(v).decode() for v in
                                    col.to_pylist()], type=pa.string())  # fmt: skip
                cols[name] = col
            w.write_table(pa.table(cols, schema=text))


def _read_csv(path: Path, schema: pa.Schema) -> pa.Table:
    import pyarrow.csv as pcsv

    text_types = {f.name: pa.string() if pa.types.is_list(f.type) else f.type for f in schema}
    # An empty cell is a null, a quoted "" an empty text (an error-free row's `error`), as
    # pyarrow's writer wrote them.
    convert = pcsv.ConvertOptions(column_types=text_types, strings_can_be_null=True,
                                  quoted_strings_can_be_null=False)  # fmt: skip
    table = pcsv.read_csv(path, convert_options=convert)
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if name in schema.names and pa.types.is_list(schema.field(name).type):
            col = pa.array([None if v is None else orjson.loads(v) for v in col.to_pylist()],
                           type=schema.field(name).type)  # fmt: skip
        cols[name] = col
    return pa.table(cols)

"""A pairs file (CSV or Parquet) read, checked whole, and its rows turned into request bodies.

What makes the whole file unusable (unreadable, a column missing, an id missing or repeated)
is a :class:`PairsError` with one line to print; what is wrong with one row is left to the
row's own validation (:func:`request_body` and ``RouteRequest``), which names the field.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow as pa

REQUIRED_COLUMNS = ("id", "origin_lat", "origin_lon", "destination_lat", "destination_lon")
OPTION_COLUMNS = ("vehicle", "max_accel", "signals", "p_red", "k", "max_snap_m", "vehicle_limits",
                  "soc_start_pct", "soc_reserve_pct", "payload_kg", "ambient_c")  # fmt: skip
"""The optional columns: ``POST /route``'s options of the same names (a row's empty cell
takes the command line's value, else the API's default)."""
MAX_LISTED = 5
"""Repeated ids named in the error line, at most."""


class PairsError(ValueError):
    """A pairs file that cannot be used at all (the message is the one line to print)."""


def read_pairs(path: str | Path) -> pa.Table:
    """The pairs file as a table: its columns as typed (Parquet) or as text (CSV, where an
    empty cell is a null), ids unique and present.

    Raises
    ------
    PairsError
        If the file is missing or unreadable (a truncated Parquet file), lacks a required
        column, or has a missing or repeated id.
    """
    path = Path(path)
    if not path.is_file():
        msg = f"{path}: no such file"
        raise PairsError(msg)
    if _is_parquet(path):
        table = _read_parquet(path)
    else:
        table = _read_csv(path)
    missing = [c for c in REQUIRED_COLUMNS if c not in table.column_names]
    if missing:
        msg = (
            f"{path}: missing column(s) {', '.join(missing)} (found: "
            f"{', '.join(table.column_names) or 'none'})"
        )
        raise PairsError(msg)
    table = table.select(
        [c for c in (*REQUIRED_COLUMNS, *OPTION_COLUMNS) if c in table.column_names]
    )
    table = table.set_column(0, "id", _ids(table.column("id"), path))
    return table


def unused_columns(path: str | Path) -> list[str]:
    """The file's columns that no request field reads (a misspelt option shows here)."""
    import pyarrow.parquet as pq

    path = Path(path)
    if _is_parquet(path):
        names = pq.read_schema(path).names
    else:
        names = _csv_header(path)
    known = {*REQUIRED_COLUMNS, *OPTION_COLUMNS}
    return [n for n in names if n not in known]


def _is_parquet(path: Path) -> bool:
    with path.open("rb") as fh:
        head = fh.read(4)
    return head == b"PAR1" or path.suffix.lower() in (".parquet", ".pq")


def _read_parquet(path: Path) -> pa.Table:
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        msg = f"{path}: not a readable Parquet file ({exc})"
        raise PairsError(msg) from exc


def _csv_header(path: Path) -> list[str]:
    import csv

    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            header = next(csv.reader(fh), None)
    except UnicodeDecodeError as exc:
        msg = f"{path}: not a readable CSV file (not UTF-8 text: {exc})"
        raise PairsError(msg) from exc
    if not header:
        msg = f"{path}: the file is empty (no header line)"
        raise PairsError(msg)
    return header


def _read_csv(path: Path) -> pa.Table:
    import pyarrow.csv as pcsv

    # Every column as text: the row's validation parses numbers as the API parses a JSON
    # string, so "4x.5" is a per-row error naming the field, not a failed file.
    header = _csv_header(path)
    convert = pcsv.ConvertOptions(column_types=dict.fromkeys(header, pa.string()),
                                  strings_can_be_null=True, null_values=[""])  # fmt: skip
    try:
        return pcsv.read_csv(path, convert_options=convert)
    except (pa.ArrowException, UnicodeDecodeError) as exc:
        msg = f"{path}: not a readable CSV file ({exc})"
        raise PairsError(msg) from exc


def _ids(ids: pa.ChunkedArray, path: Path) -> pa.Array:
    """The id column, checked present and unique; text ids that are all integers become
    integers (a CSV's ``17`` is the id 17, as in a Parquet file)."""
    import pyarrow.compute as pc

    ids = ids.combine_chunks()
    if ids.null_count:
        row = pc.index(pc.is_null(ids), True).as_py()
        msg = f"{path}: row {row + 1} has no id (every row needs one)"
        raise PairsError(msg)
    if pa.types.is_string(ids.type) or pa.types.is_large_string(ids.type):
        stripped = pc.utf8_trim_whitespace(ids)
        if len(ids) and pc.all(pc.match_substring_regex(stripped, r"^-?\d{1,18}$")).as_py():
            ids = pc.cast(stripped, pa.int64())
    elif not pa.types.is_integer(ids.type):
        msg = f"{path}: ids must be integers or text, not {ids.type}"
        raise PairsError(msg)
    counts = pc.value_counts(ids)
    repeated = pc.filter(counts.field("values"), pc.greater(counts.field("counts"), 1))
    if len(repeated):
        shown = ", ".join(str(v) for v in repeated.to_pylist()[:MAX_LISTED])
        more = f" and {len(repeated) - MAX_LISTED} more" if len(repeated) > MAX_LISTED else ""
        msg = f"{path}: {len(repeated)} id(s) repeated ({shown}{more}); every id must be unique"
        raise PairsError(msg)
    return ids


def chunks(table: pa.Table, rows_per_chunk: int) -> Iterator[list[dict[str, Any]]]:
    """The table's rows as plain dicts (nulls None, NaN kept), ``rows_per_chunk`` at a time."""
    for start in range(0, table.num_rows, rows_per_chunk):
        yield table.slice(start, rows_per_chunk).to_pylist()


def request_body(row: dict[str, Any], region: str, defaults: dict[str, Any]) -> dict[str, Any]:
    """The ``POST /route`` body one row stands for: its points, the region, and each option
    from the row, else from ``defaults`` (the command line), else left to the API's default.

    A missing coordinate is left out, so that validation names it (``origin.lat``: field
    required), as the API does for a body without it.
    """
    body: dict[str, Any] = {"region": region}
    for end in ("origin", "destination"):
        point = {}
        for axis in ("lat", "lon"):
            value = row.get(f"{end}_{axis}")
            if value is not None:
                point[axis] = value
        body[end] = point
    for name in OPTION_COLUMNS:
        value = row.get(name)
        if value is None:
            value = defaults.get(name)
        if value is not None:
            body[name] = value
    return body

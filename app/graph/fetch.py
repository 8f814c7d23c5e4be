"""``ecoroute data fetch REGION``: download a built-in region's public input files."""

from __future__ import annotations

import hashlib
import os
import urllib.error
import urllib.request
from pathlib import Path

from app.graph.regions import RegionSpec

FETCH_TIMEOUT_S = 10.0


class FetchError(RuntimeError):
    """A data file could not be downloaded."""


def fetch_region(spec: RegionSpec, data_dir: Path, *, timeout_s: float = FETCH_TIMEOUT_S,
                 force: bool = False) -> list[Path]:  # fmt: skip
    """Download the files of ``spec`` into ``data_dir`` (skipping those present).

    A region whose input files are all there downloads nothing unless ``force``: the
    default ``andorra`` reads the 2021 copy until Geofabrik's current file is fetched.

    Each URL gets ``timeout_s`` to connect and for each read, so a machine without
    internet fails within seconds with a message naming the file and the cause.
    Files are written to a temporary name, checked against their SHA-256 when
    known, then renamed into place.
    """
    if not spec.remote:
        msg = (
            f"region {spec.name!r} has no download sources (custom region or packaged data): "
            f"its files are {', '.join(map(str, spec.osm_files + spec.dem_files))}"
        )
        raise FetchError(msg)
    written: list[Path] = []
    if not force and not spec.missing_files():
        return written
    for rf in spec.remote:
        target = data_dir / rf.relpath
        if target.is_file() and not force:
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        errors = []
        for url in rf.urls:
            tmp = target.with_name(f".{target.name}.part-{os.getpid()}")
            try:
                h = hashlib.sha256()
                with urllib.request.urlopen(url, timeout=timeout_s) as resp, tmp.open("wb") as fh:
                    for chunk in iter(lambda resp=resp: resp.read(1 << 16), b""):
                        h.update(chunk)
                        fh.write(chunk)
                if rf.sha256 and h.hexdigest() != rf.sha256:
                    msg = f"checksum {h.hexdigest()} != expected {rf.sha256}"
                    raise FetchError(msg)
                os.replace(tmp, target)
                written.append(target)
                break
            except (TimeoutError, urllib.error.URLError, OSError, FetchError) as exc:
                errors.append(f"{url}: {getattr(exc, 'reason', exc)}")
                tmp.unlink(missing_ok=True)
        else:
            msg = (
                f"could not download {rf.relpath} for region {spec.name!r} "
                f"(timeout {timeout_s:g} s): {'; '.join(errors)}. Without internet, copy the "
                f"file to {target} by hand or point ECOROUTE_DATA_DIR at a folder holding it."
            )
            raise FetchError(msg)
    return written

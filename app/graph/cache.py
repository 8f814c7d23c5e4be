"""The graph cache: one directory of ``.npy`` arrays per region in ``graph_cache/``.

Layout: ``<cache>/<region>.<key16>/`` holds one ``.npy`` per array and
``meta.json`` (written last) with each array's dtype, shape, byte size and
SHA-256, so a truncated or corrupted file is detected and the region rebuilt.
A build writes into ``<cache>/.tmp-<region>-*`` and renames the finished
directory into place (atomic on POSIX); a per-region file lock
(``<region>.lock``) makes a second builder wait and then load the first one's
result. Arrays are opened with ``mmap_mode="r"``: every server worker shares
the same pages. ``meta.json`` also remembers the region's spec (its input files and
country), so a region built from files on the command line is served by name, and a
cache whose inputs are gone is served as it is (:func:`load_or_build`).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from filelock import FileLock

from app.graph.build import BUILDER_VERSION, build_arrays
from app.graph.region import ARRAY_DTYPES, RegionGraph
from app.graph.regions import InputFileError, RegionSpec

META = "meta.json"
LOCK_TIMEOUT_S = 600.0


class CacheError(RuntimeError):
    """A cached region is missing, stale, truncated or corrupt."""


def cache_key(spec: RegionSpec) -> str:
    """Hash of the input files' contents, the region's rules and the builder version."""
    h = hashlib.sha256(f"ecoroute-graph|{BUILDER_VERSION}|".encode())
    h.update(spec.input_digest().encode())
    return h.hexdigest()


def _region_dir(cache_dir: Path, spec: RegionSpec, key: str) -> Path:
    return cache_dir / f"{spec.name}.{key[:16]}"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def write_region(cache_dir: Path, spec: RegionSpec, key: str, built: dict[str, Any]) -> Path:
    """Write ``built`` arrays atomically; returns the final directory."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    final = _region_dir(cache_dir, spec, key)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{spec.name}-", dir=cache_dir))
    try:
        specs = {}
        for name, dtype in ARRAY_DTYPES.items():
            arr = np.ascontiguousarray(built["arrays"][name], dtype=dtype)
            path = tmp / f"{name}.npy"
            with path.open("wb") as fh:
                np.save(fh, arr)
                fh.flush()
                os.fsync(fh.fileno())
            specs[name] = {
                "dtype": dtype,
                "shape": list(arr.shape),
                "bytes": path.stat().st_size,
                "sha256": _sha256(path),
            }
        meta = {
            **built["meta"],
            "region": spec.name,
            "key": key,
            "builder_version": BUILDER_VERSION,
            "spec": spec.to_dict(),
            "arrays": specs,
        }
        with (tmp / META).open("w") as fh:
            json.dump(meta, fh, indent=1)
            fh.flush()
            os.fsync(fh.fileno())
        if final.exists():  # a stale or corrupt copy under the same key: replace it
            shutil.rmtree(final)
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def read_region(directory: Path, *, verify: bool = True) -> RegionGraph:
    """Open a cached region (memory-mapped); raise :class:`CacheError` if it is damaged.

    Sizes are always checked (catches truncation); ``verify`` also checks SHA-256.
    """
    meta_path = directory / META
    try:
        meta = json.loads(meta_path.read_text())
        specs = meta["arrays"]
    except (OSError, ValueError, KeyError) as exc:
        msg = f"cache {directory}: unreadable {META} ({exc})"
        raise CacheError(msg) from exc
    if set(specs) != set(ARRAY_DTYPES):
        msg = f"cache {directory}: array set differs from this builder's"
        raise CacheError(msg)
    arrays = {}
    for name, s in specs.items():
        path = directory / f"{name}.npy"
        try:
            if path.stat().st_size != s["bytes"]:
                msg = f"cache {path}: {path.stat().st_size} bytes, expected {s['bytes']}"
                raise CacheError(msg)
            if verify and _sha256(path) != s["sha256"]:
                msg = f"cache {path}: checksum mismatch"
                raise CacheError(msg)
            arr = np.load(path, mmap_mode="r") if s["bytes"] > 128 + 0 else np.load(path)
        except (OSError, ValueError) as exc:
            msg = f"cache {path}: {exc}"
            raise CacheError(msg) from exc
        if list(arr.shape) != s["shape"] or str(arr.dtype) != s["dtype"]:
            msg = f"cache {path}: shape/dtype {arr.shape}/{arr.dtype} != {s}"
            raise CacheError(msg)
        arrays[name] = arr
    return RegionGraph(name=meta["region"], arrays=arrays, meta=meta)


def _cleanup(cache_dir: Path, spec: RegionSpec, keep: Path | None) -> None:
    """Remove stale key directories and abandoned temporaries of this region (under its lock)."""
    for p in cache_dir.glob(f"{spec.name}.*"):
        if p.is_dir() and p != keep:
            shutil.rmtree(p, ignore_errors=True)
    for p in cache_dir.glob(f".tmp-{spec.name}-*"):
        shutil.rmtree(p, ignore_errors=True)


def cached_regions(cache_dir: Path) -> dict[str, Path]:
    """The newest complete cache directory of each region this builder wrote, by name."""
    found: dict[str, tuple[float, Path]] = {}
    for meta_path in Path(cache_dir).glob("*/" + META):
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, ValueError):
            continue
        if meta.get("builder_version") != BUILDER_VERSION or "region" not in meta:
            continue
        name, mtime = str(meta["region"]), meta_path.stat().st_mtime
        if meta_path.parent.name.startswith(f"{name}.") and mtime > found.get(name, (-1, None))[0]:
            found[name] = (mtime, meta_path.parent)
    return {name: d for name, (_, d) in found.items()}


def cached_spec(cache_dir: Path, name: str) -> RegionSpec | None:
    """The spec remembered with the cached region ``name`` (None when there is none)."""
    directory = cached_regions(cache_dir).get(name)
    if directory is None:
        return None
    raw = json.loads((directory / META).read_text()).get("spec")
    return RegionSpec.from_dict(raw) if raw else None


def _serve_without_inputs(
    spec: RegionSpec, cache_dir: Path, missing: InputFileError, verify: bool
) -> RegionGraph:
    """The cached build of ``spec`` when its inputs are gone (it cannot be checked against
    them: the meta says so), or the one-line error about the first missing input."""
    directory = cached_regions(cache_dir).get(spec.name)
    if directory is None:
        raise missing
    try:
        region = read_region(directory, verify=verify)
    except CacheError as exc:
        msg = f"input of region {spec.name!r} is missing and its cached build is damaged ({exc})"
        raise InputFileError(missing.path, msg) from exc
    note = (
        f"region {spec.name!r}: served from the cache {directory.name} without its input "
        f"files ({missing.path} {missing.problem}), so it is not checked against them"
    )
    region.meta["warnings"] = [*region.meta.get("warnings", []), note]
    return region


def load_or_build(
    spec: RegionSpec,
    cache_dir: Path,
    *,
    rebuild: bool = False,
    verify: bool = True,
    progress: Callable[[str], None] | None = None,
) -> RegionGraph:
    """Load ``spec`` from the cache, building it first when missing, stale or damaged.

    Without its input files (missing or empty), a region still loads from the newest
    cache this builder wrote for its name; with neither, :class:`InputFileError` names
    the first missing file.
    """
    cache_dir = Path(cache_dir)
    try:
        spec.check_files()
    except InputFileError as missing:
        if rebuild:
            raise
        return _serve_without_inputs(spec, cache_dir, missing, verify)
    key = cache_key(spec)
    final = _region_dir(cache_dir, spec, key)
    if not rebuild and (final / META).exists():
        try:
            return read_region(final, verify=verify)
        except CacheError:
            pass  # rebuilt below, under the lock
    cache_dir.mkdir(parents=True, exist_ok=True)
    with FileLock(str(cache_dir / f"{spec.name}.lock"), timeout=LOCK_TIMEOUT_S):
        # Another builder may have finished while we waited for the lock.
        if not rebuild and (final / META).exists():
            try:
                region = read_region(final, verify=True)
                _cleanup(cache_dir, spec, keep=final)
                return region
            except CacheError:
                pass
        built = build_arrays(spec, progress)
        if progress:
            progress("writing cache")
        final = write_region(cache_dir, spec, key, built)
        _cleanup(cache_dir, spec, keep=final)
    return read_region(final, verify=False)

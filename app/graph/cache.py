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

import errno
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


def _umask() -> int:
    """The process's umask, read without changing it (os.umask sets it: not thread-safe)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o022


def _who() -> str:
    uid = os.geteuid()
    try:
        import pwd

        return f"user {pwd.getpwuid(uid).pw_name} (uid {uid})"
    except (ImportError, KeyError):
        return f"uid {uid}"


class CacheFiles:
    """The open files behind a mapped region, to notice one truncated or replaced later.

    A mapped page past a truncated file's end is a SIGBUS when read, which kills the
    process without a word; :meth:`damage` (a few ``fstat`` calls) lets the server refuse
    the region before touching it. The files are held open, so a deleted or renamed
    file's pages stay valid: that is not damage.
    """

    def __init__(self, directory: Path, specs: dict[str, dict]) -> None:
        self.directory = directory
        self._fds: list[tuple[str, int, int]] = []
        for name, spec in specs.items():
            fd = os.open(directory / f"{name}.npy", os.O_RDONLY | os.O_CLOEXEC)
            self._fds.append((name, fd, int(spec["bytes"])))

    def damage(self) -> str | None:
        """Why the files no longer match the cache's metadata, or None."""
        for name, fd, size in self._fds:
            now = os.fstat(fd).st_size
            if now != size:
                return f"cache file {self.directory / name}.npy is {now} bytes, expected {size}"
        return None

    def close(self) -> None:
        for _, fd, _ in self._fds:
            os.close(fd)
        self._fds = []

    def __del__(self) -> None:
        try:
            self.close()
        except OSError:
            pass


def _raise_if_full(folder: Path, needed: int, exc: OSError) -> None:
    if shutil.disk_usage(folder).free < needed:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(folder)) from exc


def write_region(cache_dir: Path, spec: RegionSpec, key: str, built: dict[str, Any]) -> Path:
    """Write ``built`` arrays atomically; returns the final directory."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    final = _region_dir(cache_dir, spec, key)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{spec.name}-", dir=cache_dir))
    try:
        # mkdtemp makes the directory 0700: open it like any new folder (the umask's
        # choice), so that a cache built by one user can be served by another.
        os.chmod(tmp, 0o777 & ~_umask())
        specs = {}
        for name, dtype in ARRAY_DTYPES.items():
            arr = np.ascontiguousarray(built["arrays"][name], dtype=dtype)
            path = tmp / f"{name}.npy"
            with path.open("wb") as fh:
                try:
                    np.save(fh, arr)
                except OSError as exc:
                    if exc.errno is None:  # numpy's short write: say whether the disk is full
                        _raise_if_full(cache_dir, arr.nbytes, exc)
                    raise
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
    region = RegionGraph(name=meta["region"], arrays=arrays, meta=meta)
    try:
        region.cache_files = CacheFiles(directory, specs)
    except OSError as exc:
        msg = f"cache {directory}: {exc}"
        raise CacheError(msg) from exc
    return region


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
        built_from = _input_names(json.loads((directory / META).read_text()).get("spec") or {})
    except (OSError, ValueError):
        built_from = None  # unreadable: read_region below says so
    if built_from is not None and built_from != _input_names(spec.to_dict()):
        # Same name, other data (the 2013 `andorra` when the default became 2021): an
        # old cache must not answer for the files the spec names now.
        msg = (
            f"{missing.problem}; the cache {directory.name} was built from other files "
            f"({', '.join(built_from) or 'unknown'}), so it is not served in their place"
        )
        raise InputFileError(missing.path, msg, missing.todo)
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


def _input_names(raw_spec: dict[str, Any]) -> list[str]:
    """The OSM and DEM file names of a spec's ``to_dict`` (folders may move: names may not)."""
    return [Path(p).name for key in ("osm", "dem") for p in raw_spec.get(key, [])]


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
    if not rebuild and _exists(final / META):
        try:
            return read_region(final, verify=verify)
        except CacheError as exc:
            if isinstance(exc.__cause__, PermissionError):
                msg = (
                    f"region {spec.name!r}: the cache {final} is not readable by {_who()} "
                    f"({exc.__cause__.strerror}); make it readable by the serving user "
                    "(files 0644, folders 0755) or rebuild it as that user"
                )
                raise CacheError(msg) from exc
            # damaged: rebuilt below, under the lock
    try:
        return _build_locked(spec, cache_dir, final, key, rebuild=rebuild, progress=progress)
    except PermissionError as exc:
        if not _inside(exc.filename, cache_dir):
            raise
        msg = (
            f"region {spec.name!r} is not built in {cache_dir} and the folder is not "
            f"writable by {_who()} ({exc.strerror}: {exc.filename}); build it with "
            f"`ecoroute build {spec.name} --cache-dir {cache_dir}` as a user who can "
            "write there, or set ECOROUTE_CACHE_DIR to a writable folder"
        )
        raise CacheError(msg) from exc
    except OSError as exc:
        if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS):
            raise
        msg = (
            f"region {spec.name!r}: writing its cache into {cache_dir} failed "
            f"({exc.strerror}); nothing was kept: free space (or use a writable folder "
            "via ECOROUTE_CACHE_DIR) and start again"
        )
        raise CacheError(msg) from exc


def _exists(path: Path) -> bool:
    """``path.exists()``, but True when a parent folder is not searchable (read_region then
    says so) instead of a PermissionError traceback."""
    try:
        return path.exists()
    except PermissionError:
        return True


def _inside(filename: str | None, folder: Path) -> bool:
    if not filename:
        return True
    try:
        return Path(filename).resolve().is_relative_to(folder.resolve())
    except OSError:
        return True


def _build_locked(
    spec: RegionSpec,
    cache_dir: Path,
    final: Path,
    key: str,
    *,
    rebuild: bool,
    progress: Callable[[str], None] | None,
) -> RegionGraph:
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

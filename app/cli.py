"""The ``ecoroute`` command line.

Sub-commands register themselves in :func:`build_parser`; each is a small
function that translates arguments into calls on the library.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from app.settings import Settings


def _tqdm_progress(name: str):
    from tqdm import tqdm

    from app.graph.build import BUILD_STEPS

    bar = None  # made at the first step: a region loaded from the cache shows no bar

    def step(label: str) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=len(BUILD_STEPS), desc=f"building {name}", unit="step")
        bar.set_postfix_str(label)
        bar.update(1)
        if bar.n >= bar.total:
            bar.close()

    def close() -> None:  # before an error message, so it gets a line of its own
        if bar is not None:
            bar.close()

    step.close = close  # type: ignore[attr-defined]
    return step


def _load(name: str, settings: Settings, *, rebuild: bool = False):
    from app.graph import load_region

    progress = _tqdm_progress(name)
    try:
        return load_region(
            name,
            cache_dir=settings.cache_dir,
            data_dir=settings.data_dir,
            regions_file=settings.regions_file,
            rebuild=rebuild,
            progress=progress,
        )
    finally:
        progress.close()


def _cmd_build(args: argparse.Namespace) -> int:
    from app.graph import region_from_files
    from app.graph.cache import load_or_build
    from app.graph.regions import default_cache_dir

    settings = _settings(args)
    try:
        if args.osm:
            spec = region_from_files(args.region, args.osm, args.dem or [], args.country or "",
                                     station_files=args.stations or [])  # fmt: skip
            progress = _tqdm_progress(args.region)
            try:
                region = load_or_build(
                    spec,
                    settings.cache_dir or default_cache_dir(),
                    rebuild=args.force,
                    progress=progress,
                )
            finally:
                progress.close()
        elif args.stations:
            msg = (
                "--stations needs --osm (a custom region), or a `stations:` entry in a regions file"
            )
            raise ValueError(msg)
        else:
            region = _load(args.region, settings, rebuild=args.force)
    except (KeyError, ValueError, FileNotFoundError, MemoryError) as exc:
        print(f"ecoroute build: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 2
    s = region.summary()
    elev = s["elevation"]
    print(
        f"{s['name']}: {s['nodes']} nodes, {s['edges']} edges, stops {s['stops']}, "
        f"grade {s['grade']}, speed limits {s['speed_limit_source']} by source "
        f"{s['speed_source']}, clipped pieces {region.meta.get('clipped_pieces')}, "
        f"elevation coverage {100 * elev.get('coverage', 0.0):.1f} % of nodes "
        f"{elev.get('nodes', {})}"
    )
    print(f"{s['name']}: turn restrictions {s['turn_restrictions']}")
    print(f"{s['name']}: {len(region.stations)} charging stations "
          f"({region.meta.get('stations_dropped', 0)} left out)")  # fmt: skip
    _print_warnings("build", region)
    _build_hierarchy(region)
    _build_basemap(region, settings)
    return 0


def _build_basemap(region, settings) -> None:
    """Write the map page's basemap into the cache now, so that a server on a read-only
    cache has it (app/graph/basemap.py)."""
    import time

    from app.graph import RegionSpec
    from app.graph.basemap import load_basemap
    from app.graph.regions import default_cache_dir

    t0 = time.perf_counter()
    spec = RegionSpec.from_dict(region.meta["spec"])
    try:
        data = load_basemap(spec, settings.cache_dir or default_cache_dir())
    except FileNotFoundError as exc:
        print(f"ecoroute build: warning: no basemap: {exc}", file=sys.stderr)
        return
    print(f"{region.name}: basemap written in {time.perf_counter() - t0:.1f} s "
          f"({len(data) / 2**20:.1f} MiB gzipped)")  # fmt: skip


def _build_hierarchy(region) -> None:
    """Compute the search hierarchy's vertex order now, into the region's cache, so that a
    server's start only contracts it (the order takes minutes at 10^6 edges)."""
    import time

    from app.routing.router import RegionRouter

    t0 = time.perf_counter()
    h = RegionRouter(region).hierarchy
    print(f"{region.name}: search hierarchy ordered in {time.perf_counter() - t0:.1f} s "
          f"({h.nbytes / 2**20:.0f} MiB)")  # fmt: skip


def _print_warnings(command: str, region) -> None:
    for text in region.meta.get("warnings", []):
        print(f"ecoroute {command}: warning: {text}", file=sys.stderr)


def _cmd_fetch(args: argparse.Namespace) -> int:
    from app.graph import default_data_dir, get_region
    from app.graph.fetch import FetchError, fetch_region

    settings = _settings(args)
    data_dir = settings.data_dir or default_data_dir()
    try:
        spec = get_region(args.region, data_dir, regions_file=settings.regions_file)
        written = fetch_region(spec, data_dir, timeout_s=args.timeout, force=args.force)
    except (KeyError, FetchError) as exc:
        print(f"ecoroute data fetch: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 1
    print(f"{args.region}: {len(written)} file(s) downloaded into {data_dir}")
    return 0


SERVE_OPTIONS = ("host", "port", "workers", "log_level")


def _settings(args: argparse.Namespace, regions: tuple[str, ...] = ()) -> Settings:
    """The environment's settings with the command line's on top (only those given)."""
    given = {k: getattr(args, k) for k in SERVE_OPTIONS if getattr(args, k, None) is not None}
    if regions:
        given["regions"] = regions
    for name in ("data_dir", "cache_dir", "regions_file"):
        if getattr(args, name, None):
            given[name] = Path(getattr(args, name))
    return Settings(**given)


def _export(settings: Settings) -> None:
    """Put the settings in the environment: worker processes re-import app.main and read
    them there (``Settings()``), so they serve what the command line asked for."""
    for name, value in settings.model_dump(mode="json").items():
        var = f"ECOROUTE_{name.upper()}"
        if value is None:
            os.environ.pop(var, None)
        elif isinstance(value, list):
            os.environ[var] = ",".join(map(str, value))
        else:
            os.environ[var] = str(value).lower() if isinstance(value, bool) else str(value)


def _cmd_serve(args: argparse.Namespace) -> int:
    import tempfile

    import uvicorn

    from app.graph.cache import CacheError

    settings = _settings(args, tuple(args.region or ()))
    # Build (with a progress bar) before the server starts; the workers then load the
    # regions from the cache, memory-mapped: one copy of the arrays in the page cache.
    loaded, refused = {}, {}
    for name in settings.regions:
        try:
            loaded[name] = _load(name, settings)
        except (KeyError, ValueError, OSError, CacheError, MemoryError) as exc:
            refused[name] = str(exc.args[0] if exc.args else exc)
            print(f"ecoroute serve: region {name} refused: {refused[name]}", file=sys.stderr)
    if settings.regions and not loaded:
        if len(refused) > 1:  # one refused region: its own line says it all
            print("ecoroute serve: no region could be loaded", file=sys.stderr)
        return 2
    for region in loaded.values():
        _print_warnings("serve", region)
    run = {
        "host": settings.host,
        "port": settings.port,
        "log_level": settings.log_level,
        "access_log": False,  # ours is structured (app.api.logs)
        "timeout_graceful_shutdown": 10,
        "timeout_keep_alive": settings.keep_alive_s,
    }
    if settings.workers == 1:
        from app.main import create_app

        app = create_app(settings)
        app.state.regions = loaded
        app.state.refused.update(refused)
        uvicorn.run(app, **run)
        return 0
    _export(settings)
    # Metrics summed over the workers (prometheus-client's multiprocess mode).
    with tempfile.TemporaryDirectory(prefix="ecoroute-metrics-") as metrics_dir:
        os.environ["PROMETHEUS_MULTIPROC_DIR"] = metrics_dir
        uvicorn.run("app.main:app", workers=settings.workers, **run)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ecoroute",
        description="Eco-routing for battery electric vehicles.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="run the HTTP API with uvicorn")
    serve.add_argument("--host", help="interface to bind (default 127.0.0.1)")
    serve.add_argument("--port", type=int, help="TCP port (default 8000)")
    serve.add_argument(
        "--workers", type=int, help="server processes sharing the mapped regions (default 1)"
    )
    serve.add_argument(
        "--region",
        action="append",
        metavar="NAME",
        help="region to load (repeatable), built into graph_cache/ first if needed",
    )
    serve.add_argument("--log-level", help="log level (default info)")
    serve.set_defaults(func=_cmd_serve)

    def _dirs(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--data-dir", help="OSM/DEM folder (default $ECOROUTE_DATA_DIR or ../shared/data)"
        )
        p.add_argument(
            "--cache-dir", help="graph cache (default $ECOROUTE_CACHE_DIR or graph_cache/)"
        )
        p.add_argument("--regions-file", help="YAML file of custom regions")

    _dirs(serve)
    build = sub.add_parser("build", help="build a region's graph into graph_cache/")
    build.add_argument(
        "region", metavar="REGION", help="built-in/configured region, or a new name with --osm"
    )
    build.add_argument(
        "--osm", action="append", metavar="FILE", help="OSM file of a custom region (repeatable)"
    )
    build.add_argument(
        "--dem", action="append", metavar="FILE", help="DEM file of a custom region (repeatable)"
    )
    build.add_argument(
        "--stations", action="append", metavar="FILE",
        help="charging stations (CSV or GeoJSON) beside the OSM's, custom region (repeatable)",
    )  # fmt: skip
    build.add_argument(
        "--country", help="ISO country code of a custom region (implicit speed limits)"
    )
    build.add_argument("--force", action="store_true", help="rebuild even if the cache is valid")
    _dirs(build)
    build.set_defaults(func=_cmd_build)

    data = sub.add_parser("data", help="input data")
    data_sub = data.add_subparsers(dest="data_command", required=True)
    fetch = data_sub.add_parser("fetch", help="download a region's OSM extract and SRTM tiles")
    fetch.add_argument("region", metavar="REGION")
    fetch.add_argument(
        "--timeout", type=float, default=10.0, help="seconds per connection/read (default 10)"
    )
    fetch.add_argument("--force", action="store_true", help="download even files already present")
    _dirs(fetch)
    fetch.set_defaults(func=_cmd_fetch)
    from app.batch.command import add_parser as add_batch_parser

    add_batch_parser(sub, _dirs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())

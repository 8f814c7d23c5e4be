"""The ``ecoroute`` command line.

Sub-commands register themselves in :func:`build_parser`; each is a small
function that translates arguments into calls on the library.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence


def _cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from app.main import create_app
    from app.settings import Settings

    regions = tuple(args.region or ())
    # Workers started by uvicorn re-import app.main; the environment carries the settings.
    os.environ["ECOROUTE_REGIONS"] = ",".join(regions)
    app = create_app(Settings(regions=regions))
    uvicorn.run(app, host=args.host, port=args.port, log_level=args.log_level)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ecoroute",
        description="Eco-routing for battery electric vehicles.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="run the HTTP API with uvicorn")
    serve.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    serve.add_argument(
        "--region",
        action="append",
        metavar="NAME",
        help="region to load (repeatable), built into graph_cache/ first if needed",
    )
    serve.add_argument("--log-level", default="info", help="uvicorn log level (default info)")
    serve.set_defaults(func=_cmd_serve)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())

"""Run every benchmark module, or those named: ``python -m benchmarks synthesis energy``."""

from __future__ import annotations

import importlib
import pkgutil
import sys

import benchmarks


def main(argv: list[str]) -> int:
    names = sorted(
        m.name for m in pkgutil.iter_modules(benchmarks.__path__) if m.name.startswith("bench_")
    )
    if {"-h", "--help"} & set(argv):
        print(__doc__)
        print("available:", ", ".join(n.removeprefix("bench_") for n in names))
        print("options such as --quick or --part=NAME are read by the benchmark named")
        return 0
    wanted = [f"bench_{a.removeprefix('bench_')}" for a in argv if not a.startswith("-")] or names
    unknown = sorted(set(wanted) - set(names))
    if unknown:
        print(f"unknown benchmark(s): {', '.join(unknown)}; available: {', '.join(names)}")
        return 2
    for name in wanted:
        print(f"\n=== {name} ===", flush=True)
        importlib.import_module(f"benchmarks.{name}").main()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

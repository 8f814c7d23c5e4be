"""Our state of charge against FASTSim 3's, for the Renault Zoe, on the same Andorra routes.

``python -m benchmarks soc_fastsim [--pairs=N] [--seed=S]`` (about 1 s a route).

Routes: the eco route (k = 1, signals red: one profile per route) between seeded Andorra
pairs (``bench_route.pairs_in_band``), synthesized for ``zoe-2022``. Each profile is
driven on FASTSim's Zoe (``benchmarks/fastsim_drive.py``: grade by distance, 1 s steps,
its own process) from a start SoC, and our SoC
(:func:`app.energy.battery.soc_along` over our full model's terminal power of the same
profile) is read at FASTSim's instants. FASTSim's SoC is a share of its 54.66 kWh
``energy_capacity`` between ``min_soc`` 0.029 and ``max_soc`` 0.98; ours is a share of
the usable window (51.984 kWh, the same window), so FASTSim's is mapped to it:
``(soc − 0.029) / (0.98 − 0.029)``. Only the runs FASTSim follows (met every step, no
refusal) are compared; the others are counted. ``--write`` puts the table in
``docs/validation.md`` (its section ``State of charge``, which ``python -m benchmarks
validation`` keeps when it rewrites the page).
"""

from __future__ import annotations

import io
import re
import sys
import time
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np

from app.energy import evaluate, load_vehicle
from app.energy.battery import soc_along
from app.graph import load_region
from app.routing.router import RegionRouter, RouteOptions
from benchmarks.bench_route import pairs_in_band
from benchmarks.fastsim_drive import Worker, _vehicle_dict, resample

CASES = ((0.5, "shipped"), (0.5, "mirrored"), (0.9, "shipped"))
"""(FASTSim start SoC of its capacity, its motor table): mid-range; mid-range with the
table mirrored to regeneration (the one modelling difference docs/validation.md §1 found);
high, nearer the charge limits."""


def _opt(argv: list[str], name: str, default: str) -> str:
    for a in argv:
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return default


def _window() -> tuple[float, float]:
    res = _vehicle_dict()["pt_type"]["BEV"]["res"]
    return float(res["min_soc"]), float(res["max_soc"])


def measure(n_pairs: int, seed: int, log=print) -> dict:
    zoe = load_vehicle("zoe-2022")
    rr = RegionRouter(load_region("andorra"))
    options = RouteOptions(signals="red", k=1)
    lo, hi = _window()
    rows = {c: [] for c in CASES}
    skipped = {c: {} for c in CASES}
    t0 = time.perf_counter()
    pairs = pairs_in_band(rr.region, np.random.default_rng(seed), n_pairs)
    with Worker() as fastsim:
        for o, d, _ in pairs:
            try:
                (ev,), _ = rr.route(rr.snap(*o), rr.snap(*d), zoe, options)
            except LookupError:
                continue
            prof = ev.profile
            ours = evaluate(prof, zoe)
            trace = resample(prof)
            for case in CASES:
                start, table = case
                ours_start = 100.0 * (start - lo) / (hi - lo)
                soc = soc_along(ours.trace.terminal_w, ours.steps.dt_s, zoe, ours_start)
                run = fastsim.drive(trace, soc_start=start, regen_table=table)
                if not run.followed or not run.soc:
                    why = (run.error or "trace not followed")[:60]
                    skipped[case][why] = skipped[case].get(why, 0) + 1
                    continue
                fs = 100.0 * (np.asarray(run.soc) - lo) / (hi - lo)
                at = np.interp(trace.t_s, prof.t_s, soc.soc_pct)
                fs_drop, our_drop = ours_start - fs[-1], ours_start - at[-1]
                rows[case].append({
                    "km": prof.distance_m / 1000, "fs_drop": fs_drop, "our_drop": our_drop,
                    "arrival_diff": at[-1] - fs[-1], "max_diff": float(np.max(np.abs(at - fs))),
                    "fs_max": float(fs.max()), "regen_lost_kwh": soc.regen_lost_j / 3.6e6,
                })  # fmt: skip
    log(f"{len(pairs)} pairs in {time.perf_counter() - t0:.0f} s")
    return {"rows": rows, "skipped": skipped, "window": (lo, hi), "seed": seed}


def _p(x, q):
    return float(np.percentile(x, q)) if len(x) else float("nan")


def print_results(out: dict) -> None:
    lo, hi = out["window"]
    print(f"\nZoe ZE50, Andorra eco routes (seed {out['seed']}, signals red), FASTSim window "
          f"{lo}-{hi}; SoC in % of the usable window\n")  # fmt: skip
    print("| FASTSim start (ours), motor table | routes | median km | SoC used, FASTSim p50 | "
          "ours / FASTSim where FASTSim used >= 1 pp, p50 [p5, p95] | arrival diff pp, p50 "
          "[p5, p95] | max diff along the route pp, p95 / max | regen lost, ours kWh max | "
          "not compared |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for (start, table), rows in out["rows"].items():
        ours_start = 100.0 * (start - lo) / (hi - lo)
        fs_drop = np.array([r["fs_drop"] for r in rows])
        ratio = np.array([r["our_drop"] / r["fs_drop"] for r in rows if abs(r["fs_drop"]) >= 1.0])
        diff = np.array([r["arrival_diff"] for r in rows])
        mx = np.array([r["max_diff"] for r in rows])
        lost = max((r["regen_lost_kwh"] for r in rows), default=float("nan"))
        skipped = ", ".join(f"{n} {why}" for why, n in out["skipped"][(start, table)].items())
        print(f"| {start} ({ours_start:.2f} %), {table} | {len(rows)} | "
              f"{np.median([r['km'] for r in rows]):.1f} | {_p(fs_drop, 50):.2f} pp | "
              f"{_p(ratio, 50):.4f} [{_p(ratio, 5):.4f}, {_p(ratio, 95):.4f}] | "
              f"{_p(diff, 50):+.3f} [{_p(diff, 5):+.3f}, {_p(diff, 95):+.3f}] | "
              f"{_p(mx, 95):.3f} / {mx.max() if mx.size else float('nan'):.3f} | {lost:.3f} | "
              f"{skipped or 0} |")  # fmt: skip


BEGIN, END = "<!-- soc_fastsim -->", "<!-- /soc_fastsim -->"
DOC = Path(__file__).resolve().parents[1] / "docs" / "validation.md"


def keep_section(path: Path, text: str) -> str:
    """``text`` (a new validation page) with the SoC section of the page at ``path``, if
    it has one, put back before its "Regenerating" section."""
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    m = re.search(re.escape(BEGIN) + ".*?" + re.escape(END), old, flags=re.S)
    if not m or BEGIN in text:
        return text
    at = text.find("## Regenerating")
    at = len(text) if at < 0 else at
    return text[:at] + m.group(0) + "\n\n" + text[at:]


def write_section(table: str, path: Path = DOC) -> None:
    """Put ``table`` (this benchmark's printout) in ``path``'s SoC section."""
    body = (f"{BEGIN}\n## State of charge against FASTSim\n\n"
            "`python -m benchmarks soc_fastsim --write` (benchmarks/bench_soc_fastsim.py: how "
            "the routes are drawn, how FASTSim's SoC is mapped to the usable window). The "
            "shipped FASTSim motor table credits every regenerating step at its zero-power "
            "efficiency (§1), so FASTSim regenerates less and its SoC falls a little more; "
            "with the table mirrored, the one modelling difference removed, the two SoC "
            "traces agree to a few hundredths of a point all along the route. From 0.9 nothing "
        "changes: the Zoe's regeneration (at most its motor's 100 kW) stays below both models' "
        "charge limits at that SoC. From FASTSim's maximum SoC it refuses the first "
        "regenerating step (§1), so a full battery cannot be compared; "
        "tests/energy/test_battery.py checks ours (a full battery takes nothing and reports "
        "what it lost).\n"
            f"{table.rstrip()}\n{END}")  # fmt: skip
    text = path.read_text(encoding="utf-8")
    m = re.search(re.escape(BEGIN) + ".*?" + re.escape(END), text, flags=re.S)
    if m:
        text = text[: m.start()] + body + text[m.end() :]
    else:
        at = text.find("## Regenerating")
        at = len(text) if at < 0 else at
        text = text[:at] + body + "\n\n" + text[at:]
    path.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    out = measure(int(_opt(argv, "--pairs", "60")), int(_opt(argv, "--seed", "2041")))
    buf = io.StringIO()
    with redirect_stdout(buf):
        print_results(out)
    print(buf.getvalue())
    if "--write" in argv:
        write_section(buf.getvalue())


if __name__ == "__main__":
    main()

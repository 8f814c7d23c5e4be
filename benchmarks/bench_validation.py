"""Validation of the route energies: against FASTSim 3, predictive against full, red and green.

``python -m benchmarks validation [--quick] [--out=DIR] [--label=TEXT] [--save-baseline]``
writes ``docs/validation.md``, its plots ``docs/validation_*.png`` and its headline figures
``docs/validation.json`` (``--out``: another folder; ``--quick``: a few pairs per region,
written only with ``--out``, the test suite runs it). ``--save-baseline`` also keeps the
headline figures as ``validation_baseline.json``; later runs add a table against them.

Seeded origin/destination pairs (points a quarter to three quarters along random edges,
at least 300 m apart) on Andorra, Monaco and Helsinki are routed by
:meth:`RegionRouter.route <app.routing.router.RegionRouter.route>` for every catalogued
vehicle (k = 3, max_accel 2.5 m/s², signals expected, p_red 0.5). Over the distinct
candidates of each answer:

1. **FASTSim** (zoe-2022 answers): every candidate's synthesized profile (each signal
   case) is driven on FASTSim 3.1's own Zoe (:mod:`benchmarks.fastsim_drive`, which
   handles its three pitfalls); our eco pick against FASTSim's, the FASTSim regret when
   they differ, per-route ratios ours / FASTSim, and the share of profiles FASTSim can
   follow.
2. **Predictive vs full** (every vehicle): the predictive pick against the full model's
   best, its regret, and the per-route error (predictive − full) / max(|full|, 0.25 kWh).
3. **Red / green** (leaf-2013, thesis §2.8): on pairs whose candidates' travel times are
   within 10 %, every candidate evaluated with all signals red and all green; the eco
   route's saving against the fastest and its time penalty, per signal case.

95 % confidence intervals are percentile bootstraps over pairs (seeded), so figures of
routes that share a pair are resampled together.
"""

from __future__ import annotations

import datetime
import json
import re
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.energy import load_vehicle
from app.graph import load_region
from app.routing import router as P
from benchmarks import fastsim_drive as F

DOCS = Path(__file__).resolve().parents[1] / "docs"
REGIONS = ("andorra", "monaco", "helsinki")
VEHICLES = ("leaf-2013", "zoe-2022", "bolt-2017")
FASTSIM_VEHICLE = "zoe-2022"
SCENARIO_VEHICLE = "leaf-2013"
OPTIONS = P.RouteOptions(max_accel_mps2=2.5, signals="expected", p_red=0.5, k=3)
SEED = 11
N_PAIRS = 100
QUICK_PAIRS = 6
MIN_CROW_M = 300.0
J_PER_KWH = 3.6e6
PICK_TOL = 0.005
"""A pick is "within" when its regret is at most 0.5 %."""
REGRET_FLOOR_KWH = P.SAVING_FLOOR_J / J_PER_KWH
"""Regrets and savings are relative to max(|best|, 0.1 kWh), as the router's savings are."""
ERROR_FLOOR_KWH = 0.25
"""Per-route errors are relative to max(|reference|, 0.25 kWh) (issue 11's definition)."""
RATIO_MIN_KWH = 0.05
"""Ratios ours / FASTSim are taken where FASTSim's energy is at least this (a downhill
route's net energy can be ~0, and a ratio to nearly nothing says nothing)."""
FINE_PAIRS = 15
"""Pairs per region (the first ones) also driven on FASTSim at the profiles' 0.1 s step."""
TTT_BAND = 0.10
N_BOOT = 2000
CASES = ("red", "green", "expected")


# ---------------------------------------------------------------------------- data
@dataclass
class Candidate:
    """One distinct candidate of an answer (energies in kWh)."""

    energy_kwh: float  # predictive + accessory: what the router ranks by
    energy_full_kwh: float
    ttt_s: float
    distance_m: float
    feasible: bool
    climb_m: float  # height change, end minus start
    fs_kwh: float = float("nan")  # FASTSim, signal cases weighted as ours are
    fs_followed: bool = False
    fs_error: str = ""
    fs_climb_err_m: float = float("nan")  # FASTSim's charged climb − the route's (worst case)
    fs_soc_max: float = float("nan")
    fs_instant_kwh: float = float("nan")  # FASTSim with the grade sampled at the instants
    fs_instant_followed: bool = False
    instant_climb_err_m: float = float("nan")  # that trace's climb − the route's (worst)
    fs_mirror_kwh: float = float("nan")  # FASTSim with its efficiency table mirrored to regen
    fs_mirror_followed: bool = False
    fs_fine_kwh: float = float("nan")  # FASTSim at a 0.1 s step (full run only)
    fs_fine_followed: bool = False
    red: tuple[float, float] = (float("nan"), float("nan"))  # (energy_kwh, ttt_s) all red
    green: tuple[float, float] = (float("nan"), float("nan"))
    n_profiles: int = 1
    n_followed: int = 0


@dataclass
class Answer:
    region: str
    vehicle: str
    origin: tuple[float, float]
    destination: tuple[float, float]
    candidates: list[Candidate] = field(default_factory=list)


def mid_edge_pairs(rr: P.RegionRouter, rng: np.random.Generator):
    """Endless (origin, destination) (lon, lat) pairs: points a quarter to three quarters
    along two random edges, at least :data:`MIN_CROW_M` apart as the crow flies."""
    r = rr.region
    lat0 = np.radians(float(np.mean(r.node_lat)))
    while True:
        pts = []
        for e in rng.integers(r.n_edges, size=2):
            e = int(e)
            length = float(r.edge_length_m[e])
            coords = rr.path_coordinates([e], 0.0, rng.uniform(0.25, 0.75) * length)
            pts.append((float(coords[-1][0]), float(coords[-1][1])))
        dx = (pts[1][0] - pts[0][0]) * 111_320 * np.cos(lat0)
        dy = (pts[1][1] - pts[0][1]) * 110_540
        if np.hypot(dx, dy) >= MIN_CROW_M:
            yield pts[0], pts[1]


def _distinct(routes: list[P.EvaluatedRoute]) -> list[P.EvaluatedRoute]:
    seen, out = set(), []
    for ev in routes:
        key = (tuple(ev.edges), round(ev.start_offset_m, 3), round(ev.end_offset_m, 3))
        if key not in seen:
            seen.add(key)
            out.append(ev)
    return out


def _candidate(ev: P.EvaluatedRoute) -> Candidate:
    prof = ev.profile
    climb = float(F.profile_heights(prof)[-1]) if prof is not None else 0.0
    return Candidate(
        energy_kwh=ev.energy_j / J_PER_KWH,
        energy_full_kwh=ev.energy_full_j / J_PER_KWH,
        ttt_s=ev.ttt_s,
        distance_m=ev.distance_m,
        feasible=bool(ev.feasible),
        climb_m=climb,
        n_profiles=len(ev.cases),
    )


def _drive_on_fastsim(
    c: Candidate, ev: P.EvaluatedRoute, fs: F.Worker, *, fine: bool, worst: dict
) -> None:
    """FASTSim's energy of every signal case of ``ev`` (weighted as ours), with the checks;
    ``worst`` keeps the profile whose instant-sampled grade misses its climb most."""
    e = e_inst = e_mirror = e_fine = 0.0
    followed = inst_followed = mirror_followed = fine_followed = True
    climb_err, inst_err, soc_max, n_followed, errors = 0.0, 0.0, 0.0, 0, []
    for weight, prof in ev.cases:
        want = float(F.profile_heights(prof)[-1])
        trace = F.resample(prof)
        run = fs.drive(trace)
        e += weight * run.energy_j
        followed &= run.followed
        n_followed += run.followed
        if run.error:
            errors.append(run.error)
        if run.followed:
            charged = run.ascent_j / (run.mass_kg * F.FASTSIM_G_MPS2)
            climb_err = max(climb_err, abs(charged - want), key=abs)
            soc_max = max(soc_max, run.soc_max)
        inst = F.resample(prof, grade_by="instant")
        inst_err = max(inst_err, inst.climb_m - want, key=abs)
        if abs(inst.climb_m - want) > abs(worst.get("err_m", 0.0)):
            worst.update(err_m=inst.climb_m - want, profile=prof, distance_m=ev.distance_m)
        run_i = fs.drive(inst, history=False)
        e_inst += weight * run_i.energy_j
        inst_followed &= run_i.followed
        run_m = fs.drive(trace, regen_table="mirrored", history=False)
        e_mirror += weight * run_m.energy_j
        mirror_followed &= run_m.followed
        if fine:
            run_f = fs.drive(F.resample(prof, 0.1), history=False)
            e_fine += weight * run_f.energy_j
            fine_followed &= run_f.followed
    c.fs_kwh, c.fs_followed, c.fs_error = e / J_PER_KWH, followed, "; ".join(errors)
    c.fs_climb_err_m = climb_err if followed else float("nan")
    c.fs_soc_max = soc_max if followed else float("nan")
    c.fs_instant_kwh, c.fs_instant_followed = e_inst / J_PER_KWH, inst_followed
    c.instant_climb_err_m = inst_err
    c.fs_mirror_kwh, c.fs_mirror_followed = e_mirror / J_PER_KWH, mirror_followed
    c.n_followed = n_followed
    if fine:
        c.fs_fine_kwh, c.fs_fine_followed = e_fine / J_PER_KWH, fine_followed


def collect(
    name: str, n_pairs: int, fs: F.Worker, *, fine: bool, worst: dict, log=print
) -> dict[str, list[Answer]]:
    """Every vehicle's answers for ``n_pairs`` seeded pairs of region ``name``, with the
    FASTSim drives (zoe-2022) and the red/green evaluations (leaf-2013)."""
    rr = P.RegionRouter(load_region(name))
    vehicles = {v: load_vehicle(v) for v in VEHICLES}
    opt_red = P.RouteOptions(max_accel_mps2=OPTIONS.max_accel_mps2, signals="red", k=OPTIONS.k)
    opt_green = P.RouteOptions(max_accel_mps2=OPTIONS.max_accel_mps2, signals="green", k=OPTIONS.k)
    out: dict[str, list[Answer]] = {v: [] for v in VEHICLES}
    pairs = mid_edge_pairs(rr, np.random.default_rng([SEED, REGIONS.index(name)]))
    tries = 0
    while len(out[VEHICLES[0]]) < n_pairs:
        tries += 1
        if tries > 20 * n_pairs:
            msg = f"{name}: only {len(out[VEHICLES[0]])} of {tries} pairs could be routed"
            raise RuntimeError(msg)
        o, d = next(pairs)
        so, sd = rr.snap(*o), rr.snap(*d)
        answers = {}
        try:
            for vname, veh in vehicles.items():
                routes, _ = rr.route(so, sd, veh, OPTIONS)
                answers[vname] = _distinct(routes)
        except P.RouteNotFoundError:
            continue
        fine_pair = fine and len(out[VEHICLES[0]]) < FINE_PAIRS
        for vname, routes in answers.items():
            ans = Answer(name, vname, o, d, [_candidate(ev) for ev in routes])
            if vname == FASTSIM_VEHICLE:
                for c, ev in zip(ans.candidates, routes, strict=True):
                    before = worst.get("err_m")
                    _drive_on_fastsim(c, ev, fs, fine=fine_pair, worst=worst)
                    if worst.get("err_m") != before:
                        worst["where"] = name
            if vname == SCENARIO_VEHICLE:
                for c, ev in zip(ans.candidates, routes, strict=True):
                    for attr, opt in (("red", opt_red), ("green", opt_green)):
                        e = rr.evaluate_path(
                            ev.edges,
                            vehicles[vname],
                            opt,
                            full=False,
                            start_offset_m=ev.start_offset_m,
                            end_offset_m=ev.end_offset_m,
                        )
                        setattr(c, attr, (e.energy_j / J_PER_KWH, e.ttt_s))
            out[vname].append(ans)
    log(f"  {name}: {n_pairs} pairs routed ({tries} drawn)", flush=True)
    return out


# ---------------------------------------------------------------------------- statistics
def bootstrap(groups, stat: str = "mean", *, n_boot: int = N_BOOT, seed: int = SEED):
    """(estimate, low, high): a statistic of the pooled values and its 95 % percentile
    bootstrap interval, resampling the groups (pairs) with replacement.

    ``stat``: ``"mean"`` (a share, for 0/1 values) or a percentile ``"p50"``, ``"p10"``,
    ``"p90"`` (resampled percentiles by the inverted CDF). Written here because
    ``scipy.stats.bootstrap`` resamples single observations, and the routes of one pair
    are not independent of each other.
    """
    groups = [np.atleast_1d(np.asarray(g, dtype=np.float64)) for g in groups]
    groups = [g for g in groups if g.size]
    if not groups:
        return (float("nan"),) * 3
    sizes = np.array([g.size for g in groups])
    values = np.concatenate(groups)
    n_groups = len(groups)
    rng = np.random.default_rng(seed)
    idx = rng.integers(n_groups, size=(n_boot, n_groups))
    rows = np.arange(n_boot)[:, None] * n_groups
    counts = np.bincount((idx + rows).ravel(), minlength=n_boot * n_groups).reshape(
        n_boot, n_groups
    )
    if stat == "mean":
        est = float(values.mean())
        sums = np.array([g.sum() for g in groups])
        boots = (counts @ sums) / (counts @ sizes)
    else:
        q = float(stat.removeprefix("p"))
        est = float(np.percentile(values, q))
        order = np.argsort(values, kind="stable")
        gid = np.repeat(np.arange(n_groups), sizes)[order]
        cw = np.cumsum(counts[:, gid], axis=1)
        k = np.sum(cw < (q / 100.0) * cw[:, -1:], axis=1)
        boots = values[order][np.minimum(k, values.size - 1)]
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return est, float(lo), float(hi)


def _rel(diff, ref, floor):
    return diff / np.maximum(np.abs(ref), floor)


def pick_figures(answers: list[Answer], ours: str, ref: str) -> dict:
    """How often the least ``ours`` is the least ``ref`` among the candidates of a pair,
    over pairs with at least two candidates (all with a finite ``ref``)."""
    agree, within, regret = [], [], []
    for a in answers:
        cs = a.candidates
        r = np.array([getattr(c, ref) for c in cs])
        if len(cs) < 2 or not np.all(np.isfinite(r)):
            continue
        o = np.array([getattr(c, ours) for c in cs])
        i, best = int(np.argmin(o)), float(r.min())
        reg = 100.0 * _rel(r[i] - best, best, REGRET_FLOOR_KWH)
        agree.append(float(r[i] == best))
        within.append(float(reg <= 100.0 * PICK_TOL))
        regret.append(float(reg))
    regret = np.array(regret)
    when = regret[regret > 0]
    return {
        "n": len(agree),
        "agree": bootstrap(agree, "mean"),
        "within": bootstrap(within, "mean"),
        "regret_mean": bootstrap(regret, "mean"),
        "regret_when_mean": bootstrap(when, "mean"),
        "regret_when_n": int(when.size),
        "regret_max": float(regret.max(initial=0.0)),
    }


def fastsim_figures(answers: list[Answer]) -> dict:
    """FASTSim figures of one region's (or all) zoe-2022 answers."""
    cands = [c for a in answers for c in a.candidates]
    followed_pairs = [a for a in answers if all(c.fs_followed for c in a.candidates)]
    out = {
        "pairs": len(answers),
        "candidates": len(cands),
        "profiles": sum(c.n_profiles for c in cands),
        "profiles_followed": bootstrap(
            [
                [c.n_followed / c.n_profiles for c in a.candidates for _ in range(c.n_profiles)]
                for a in answers
            ],
            "mean",
        ),
        "candidates_followed": bootstrap(
            [[float(c.fs_followed) for c in a.candidates] for a in answers], "mean"
        ),
        "pairs_followed": bootstrap(
            [float(all(c.fs_followed for c in a.candidates)) for a in answers], "mean"
        ),
        "ours_infeasible": sum(not c.feasible for c in cands),
        "ours_infeasible_fs_followed": sum(not c.feasible and c.fs_followed for c in cands),
        "ours_feasible_fs_missed": sum(c.feasible and not c.fs_followed for c in cands),
        "fs_errors": sum(bool(c.fs_error) and F.Worker.CRASH not in c.fs_error for c in cands),
        "fs_crashes": sum(F.Worker.CRASH in c.fs_error for c in cands),
        "fs_error_kinds": Counter(
            re.sub(r"\d+(\.\d+)?", "…", c.fs_error.split("; ")[0])
            for c in cands
            if c.fs_error and F.Worker.CRASH not in c.fs_error
        ).most_common(3),
        "pick": pick_figures(followed_pairs, "energy_kwh", "fs_kwh"),
        "pick_full": pick_figures(followed_pairs, "energy_full_kwh", "fs_kwh"),
        "pick_mirror": pick_figures(
            [a for a in answers if all(c.fs_mirror_followed for c in a.candidates)],
            "energy_kwh",
            "fs_mirror_kwh",
        ),
    }
    for key, attr, ref, ok in (
        ("pred", "energy_kwh", "fs_kwh", "fs_followed"),
        ("full", "energy_full_kwh", "fs_kwh", "fs_followed"),
        ("mpred", "energy_kwh", "fs_mirror_kwh", "fs_mirror_followed"),
        ("mfull", "energy_full_kwh", "fs_mirror_kwh", "fs_mirror_followed"),
    ):
        ratio = [
            [
                getattr(c, attr) / getattr(c, ref)
                for c in a.candidates
                if getattr(c, ok) and getattr(c, ref) >= RATIO_MIN_KWH
            ]
            for a in answers
        ]
        err = [
            [
                100.0 * _rel(getattr(c, attr) - getattr(c, ref), getattr(c, ref), ERROR_FLOOR_KWH)
                for c in a.candidates
                if getattr(c, ok)
            ]
            for a in answers
        ]
        out[f"ratio_{key}"] = bootstrap(ratio, "p50")
        out[f"ratio_{key}_p10"] = bootstrap(ratio, "p10")
        out[f"ratio_{key}_p90"] = bootstrap(ratio, "p90")
        out[f"ratio_{key}_n"] = sum(len(r) for r in ratio)
        out[f"err_{key}"] = bootstrap(err, "p50")
        out[f"err_{key}_p90abs"] = bootstrap([np.abs(e) for e in err], "p90")
    followed = [c for c in cands if c.fs_followed]
    climb = np.array([c.fs_climb_err_m for c in followed])
    inst = np.array([c.instant_climb_err_m for c in cands])
    out["climb_err_max_m"] = float(np.abs(climb).max(initial=0.0))
    out["instant_climb_err_max_m"] = float(np.abs(inst).max(initial=0.0))
    out["instant_climb_err_p90_m"] = float(np.percentile(np.abs(inst), 90)) if inst.size else 0.0
    out["soc_max"] = float(np.nanmax([c.fs_soc_max for c in followed])) if followed else np.nan
    both = [
        a
        for a in followed_pairs
        if all(c.fs_instant_followed for c in a.candidates) and len(a.candidates) >= 2
    ]
    swaps = [
        float(
            np.argmin([c.fs_instant_kwh for c in a.candidates])
            != np.argmin([c.fs_kwh for c in a.candidates])
        )
        for a in both
    ]
    out["instant_swaps"] = (int(sum(swaps)), len(swaps))
    inst_err = [
        [
            100.0 * _rel(c.fs_instant_kwh - c.fs_kwh, c.fs_kwh, ERROR_FLOOR_KWH)
            for c in a.candidates
            if c.fs_followed and c.fs_instant_followed
        ]
        for a in answers
    ]
    out["instant_err_p90abs"] = bootstrap([np.abs(e) for e in inst_err], "p90")
    fine = [c for c in followed if c.fs_fine_followed and np.isfinite(c.fs_fine_kwh)]
    if fine:
        d = np.array(
            [100.0 * _rel(c.fs_kwh - c.fs_fine_kwh, c.fs_fine_kwh, ERROR_FLOOR_KWH) for c in fine]
        )
        out["step_1s_vs_01s"] = (
            float(np.median(d)),
            float(np.percentile(np.abs(d), 90)),
            float(np.abs(d).max()),
            len(fine),
        )
    return out


def predictive_figures(answers: list[Answer]) -> dict:
    """Predictive (ranking) energy against the full model's, over each pair's candidates."""
    err = [
        [
            100.0 * _rel(c.energy_kwh - c.energy_full_kwh, c.energy_full_kwh, ERROR_FLOOR_KWH)
            for c in a.candidates
        ]
        for a in answers
    ]
    ratio = [
        [
            c.energy_kwh / c.energy_full_kwh
            for c in a.candidates
            if c.energy_full_kwh >= RATIO_MIN_KWH
        ]
        for a in answers
    ]
    cands = [c for a in answers for c in a.candidates]
    return {
        "pick": pick_figures(answers, "energy_kwh", "energy_full_kwh"),
        "err_median": bootstrap(err, "p50"),
        "err_p90": bootstrap(err, "p90"),
        "err_p90abs": bootstrap([np.abs(e) for e in err], "p90"),
        "ratio_median": bootstrap(ratio, "p50"),
        "routes": len(cands),
        "infeasible": sum(not c.feasible for c in cands),
    }


def scenario_rows(answers: list[Answer]) -> list[dict]:
    """Per pair whose candidates' expected travel times are within :data:`TTT_BAND`: the
    eco route's saving and time penalty against the fastest, in each signal case."""
    rows = []
    for a in answers:
        cs = a.candidates
        t = np.array([c.ttt_s for c in cs])
        if len(cs) < 2 or t.max() > (1.0 + TTT_BAND) * t.min():
            continue
        row = {"region": a.region}
        picks = {}
        for case in CASES:
            if case == "expected":
                e = np.array([c.energy_kwh for c in cs])
            else:
                e = np.array([getattr(c, case)[0] for c in cs])
                t = np.array([getattr(c, case)[1] for c in cs])
            eco = int(np.argmin(e))
            fast = min(range(len(cs)), key=lambda i, t=t, e=e: (t[i], e[i]))
            row[case] = (
                100.0 * _rel(e[fast] - e[eco], e[fast], REGRET_FLOOR_KWH),
                100.0 * (t[eco] - t[fast]) / t[fast],
            )
            row[f"{case}_eco_energy"] = float(e[eco])
            picks[case] = eco
        row["red_green_differ"] = picks["red"] != picks["green"]
        row["expected_differs"] = picks["expected"] not in (picks["red"], picks["green"])
        rows.append(row)
    return rows


def scenario_figures(rows: list[dict]) -> dict:
    out = {"pairs": len(rows)}
    for case in CASES:
        s = [r[case][0] for r in rows]
        t = [r[case][1] for r in rows]
        out[case] = {
            "saving_median": bootstrap(s, "p50"),
            "saving_p90": bootstrap(s, "p90"),
            "penalty_median": bootstrap(t, "p50"),
            "penalty_p90": bootstrap(t, "p90"),
            "eco_is_fastest": bootstrap([float(x <= 1e-9) for x in s], "mean"),
        }
    out["red_green_differ"] = bootstrap([float(r["red_green_differ"]) for r in rows], "mean")
    differ = [r for r in rows if abs(r["green_eco_energy"] - r["red_eco_energy"]) > 1e-9]
    out["signal_pairs"] = len(differ)
    out["green_over_red"] = bootstrap(
        [r["green_eco_energy"] / r["red_eco_energy"] for r in differ if r["red_eco_energy"] > 0],
        "p50",
    )
    return out


# ---------------------------------------------------------------------------- plots
def _plots(data: dict[str, dict[str, list[Answer]]], results: dict, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = results["scenario_rows"]
    colors = dict(zip(REGIONS, ("tab:red", "tab:blue", "tab:green"), strict=True))
    names = []
    # FASTSim
    fig, axes = plt.subplots(2, 2, figsize=(14, 10))
    ax = axes[0, 0]
    lim = [0.0, 0.0]
    for name in data:
        cs = [c for a in data[name][FASTSIM_VEHICLE] for c in a.candidates if c.fs_followed]
        if not cs:
            continue
        fs = np.array([c.fs_kwh for c in cs])
        for attr, marker, lab in (
            ("energy_kwh", "o", "predictive"),
            ("energy_full_kwh", "x", "full"),
        ):
            ours = np.array([getattr(c, attr) for c in cs])
            ax.scatter(
                fs, ours, s=14, marker=marker, color=colors[name], alpha=0.6, label=f"{name}, {lab}"
            )
            lim = [min(lim[0], fs.min(), ours.min()), max(lim[1], fs.max(), ours.max())]
    ax.plot(lim, lim, color="k", lw=0.8)
    ax.set_xlabel("FASTSim Zoe (as shipped), battery energy (kWh)")
    ax.set_ylabel("ours (kWh)")
    ax.set_title("routes FASTSim follows: ours against FASTSim")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    for k, (attr, lab) in enumerate((("energy_kwh", "predictive"), ("energy_full_kwh", "full"))):
        for name in data:
            r = np.sort(
                [
                    getattr(c, attr) / c.fs_kwh
                    for a in data[name][FASTSIM_VEHICLE]
                    for c in a.candidates
                    if c.fs_followed and c.fs_kwh >= RATIO_MIN_KWH
                ]
            )
            if r.size:
                ax.step(
                    r,
                    np.arange(1, r.size + 1) / r.size,
                    where="post",
                    color=colors[name],
                    ls=("-", "--")[k],
                    label=f"{name}, {lab}",
                )
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_xlabel("ours / FASTSim, per route")
    ax.set_ylabel("share of routes (ECDF)")
    ax.set_title(f"energy ratio (FASTSim ≥ {RATIO_MIN_KWH} kWh)")
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    for name in data:
        cs = [
            c
            for a in data[name][FASTSIM_VEHICLE]
            for c in a.candidates
            if c.fs_followed and c.fs_mirror_followed
        ]
        if not cs:
            continue
        grade = np.array([100.0 * c.climb_m / c.distance_m for c in cs])
        for ref, marker, lab in (
            ("fs_kwh", "o", "FASTSim as shipped"),
            ("fs_mirror_kwh", "+", "mirrored regen table"),
        ):
            fs = np.array([getattr(c, ref) for c in cs])
            full = np.array([c.energy_full_kwh for c in cs])
            ax.scatter(
                grade,
                100.0 * _rel(full - fs, fs, ERROR_FLOOR_KWH),
                s=16,
                marker=marker,
                color=colors[name],
                alpha=0.6,
                label=f"{name}, {lab}",
            )
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("route's mean grade, height change / distance (%)")
    ax.set_ylabel(f"(full − FASTSim) / max(|FASTSim|, {ERROR_FLOOR_KWH} kWh) (%)")
    ax.set_title("full model against FASTSim, by the route's net grade")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    shares = [
        (name, f["profiles_followed"], f["pairs_followed"])
        for name, f in results["fastsim"].items()
        if name != "all"
    ]
    x = np.arange(len(shares))
    for j, (key, lab) in enumerate(((1, "profiles"), (2, "pairs, every candidate"))):
        est = np.array([100 * sh[key][0] for sh in shares])
        err = np.array(
            [[100 * (sh[key][0] - sh[key][1]), 100 * (sh[key][2] - sh[key][0])] for sh in shares]
        ).T
        ax.bar(x + 0.38 * j, est, 0.36, yerr=err, capsize=4, label=lab)
    ax.set_xticks(x + 0.19, [sh[0] for sh in shares])
    ax.set_ylabel("followed by FASTSim (%)")
    ax.set_ylim(0, 105)
    ax.set_title("share FASTSim can follow (95 % CI)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "validation_fastsim.png", dpi=80)
    plt.close(fig)
    names.append("validation_fastsim.png")
    # predictive vs full
    fig, axes = plt.subplots(1, 2, figsize=(14, 4.8))
    labels, errs, regrets = [], [], []
    for veh in VEHICLES:
        for name in data:
            ans = data[name][veh]
            labels.append(f"{veh.split('-')[0]}\n{name[:3]}")
            errs.append(
                [
                    100.0
                    * _rel(c.energy_kwh - c.energy_full_kwh, c.energy_full_kwh, ERROR_FLOOR_KWH)
                    for a in ans
                    for c in a.candidates
                ]
            )
            reg = []
            for a in ans:
                if len(a.candidates) >= 2:
                    full = np.array([c.energy_full_kwh for c in a.candidates])
                    i = int(np.argmin([c.energy_kwh for c in a.candidates]))
                    reg.append(100.0 * _rel(full[i] - full.min(), full.min(), REGRET_FLOOR_KWH))
            regrets.append(reg)
    axes[0].boxplot(errs, tick_labels=labels, whis=(10, 90), showfliers=False)
    axes[0].axhline(0, color="k", lw=0.8)
    for y in (-5, 5, 10):
        axes[0].axhline(y, color="tab:gray", lw=0.6, ls=":")
    axes[0].set_ylabel("(predictive − full) / max(|full|, 0.25 kWh) (%)")
    axes[0].set_title("per-route error (box: quartiles, whiskers: p10–p90)")
    rng = np.random.default_rng(SEED)
    for k, reg in enumerate(regrets):
        axes[1].scatter(
            k + 1 + rng.uniform(-0.2, 0.2, len(reg)), np.maximum(reg, 1e-3), s=10, alpha=0.6
        )
    axes[1].set_yscale("log")
    axes[1].axhline(100 * PICK_TOL, color="tab:gray", lw=0.8, ls=":")
    axes[1].set_xticks(np.arange(1, len(labels) + 1), labels)
    axes[1].set_ylabel("full-model regret of the predictive pick (%, 0 drawn at 0.001)")
    axes[1].set_title("regret per pair (dotted: 0.5 %)")
    fig.tight_layout()
    fig.savefig(out / "validation_predictive.png", dpi=90)
    plt.close(fig)
    names.append("validation_predictive.png")
    # red / green
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    ccolor = {"red": "tab:red", "green": "tab:green", "expected": "tab:blue"}
    style = {
        "red": {"marker": "o", "color": ccolor["red"]},
        "green": {"marker": "s", "facecolors": "none", "edgecolors": ccolor["green"]},
        "expected": {"marker": "x", "color": ccolor["expected"]},
    }
    for case in CASES:
        s = np.array([r[case][0] for r in rows])
        t = np.array([r[case][1] for r in rows])
        axes[0].scatter(t, s, s=18, alpha=0.7, label=case, **style[case])
    axes[0].set_xlabel("eco route's time penalty (%)")
    axes[0].set_ylabel("eco route's energy saving (%)")
    axes[0].set_title(f"{SCENARIO_VEHICLE}, pairs with TTT within {100 * TTT_BAND:.0f} %")
    axes[0].legend(title="signals")
    for k, (j, lab) in enumerate(((0, "energy saving (%)"), (1, "time penalty (%)"))):
        axes[1 + k].boxplot(
            [[r[case][j] for r in rows] for case in CASES], tick_labels=list(CASES), whis=(5, 95)
        )
        axes[1 + k].set_ylabel(lab)
        axes[1 + k].set_title(f"{lab.split(' (')[0]} by signal case (whiskers p5–p95)")
    fig.tight_layout()
    fig.savefig(out / "validation_redgreen.png", dpi=90)
    plt.close(fig)
    names.append("validation_redgreen.png")
    return names


def _grade_plot(worst_case: dict, out: Path) -> str | None:
    """The route whose instant-sampled grade misses its climb most: heights along it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    worst = worst_case.get("profile")
    if worst is None:
        return None
    by_d, at_i = F.resample(worst), F.resample(worst, grade_by="instant")
    s = np.concatenate(([0.0], np.cumsum(by_d.step_m)))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(worst.x_m - worst.x_m[0], F.profile_heights(worst), color="k", lw=2, label="route")
    for tr, lab, ls in (
        (by_d, "FASTSim, grade by distance", "--"),
        (at_i, "FASTSim, grade at the 1 s instants", ":"),
    ):
        ax.plot(
            s,
            np.concatenate(([0.0], np.cumsum(tr.grade[1:] * tr.step_m))),
            ls=ls,
            lw=1.5,
            label=lab,
        )
    ax.set_xlabel("distance (m)")
    ax.set_ylabel("height above the start (m)")
    ax.set_title(
        f"the climb FASTSim charges ({worst_case['where']}, "
        f"{worst_case['distance_m'] / 1e3:.1f} km)"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "validation_grade.png", dpi=90)
    plt.close(fig)
    return "validation_grade.png"


# ---------------------------------------------------------------------------- report
def _ci(x, pct: bool = True, digits: int = 0) -> str:
    est, lo, hi = x
    if not np.isfinite(est):
        return "—"
    k = 100.0 if pct else 1.0
    unit = " %" if pct else ""
    return f"{k * est:.{digits}f}{unit} [{k * lo:.{digits}f}, {k * hi:.{digits}f}]"


def _v(x, digits: int = 1, unit: str = " %") -> str:
    est, lo, hi = x
    if not np.isfinite(est):
        return "—"
    return f"{est:.{digits}f}{unit} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "log", "-1", "--format=%h %cs"],
            capture_output=True,
            text=True,
            check=True,
            cwd=DOCS.parent,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown commit"


def headline(results: dict) -> dict[str, float]:
    """The figures compared with the baseline (``validation_baseline.json``)."""
    h: dict[str, float] = {}
    for name, f in results["fastsim"].items():
        h[f"FASTSim {name}: profiles followed (%)"] = 100 * f["profiles_followed"][0]
        h[f"FASTSim {name}: pairs with every candidate followed (%)"] = 100 * f["pairs_followed"][0]
        h[f"FASTSim {name}: our eco pick = FASTSim's (%)"] = 100 * f["pick"]["agree"][0]
        h[f"FASTSim {name}: predictive / FASTSim, median"] = f["ratio_pred"][0]
        h[f"FASTSim {name}: full / FASTSim, median"] = f["ratio_full"][0]
        h[f"FASTSim {name}: full / mirrored FASTSim, median"] = f["ratio_mfull"][0]
    for (veh, name), f in results["predictive"].items():
        key = f"predictive {veh} {name}"
        h[f"{key}: pick within 0.5 % (%)"] = 100 * f["pick"]["within"][0]
        h[f"{key}: mean regret (%)"] = f["pick"]["regret_mean"][0]
        h[f"{key}: error median (%)"] = f["err_median"][0]
        h[f"{key}: error p90 (%)"] = f["err_p90"][0]
        h[f"{key}: routes we flag infeasible (%)"] = 100 * f["infeasible"] / max(f["routes"], 1)
    for case in CASES:
        f = results["scenario"][case]
        h[f"red/green {case}: eco saving median (%)"] = f["saving_median"][0]
        h[f"red/green {case}: time penalty median (%)"] = f["penalty_median"][0]
    return {k: float(v) for k, v in h.items()}


def _targets_met(f: dict) -> list[str]:
    """Which of issue 11's predictive targets a (vehicle, region) cell misses."""
    miss = []
    if not f["pick"]["within"][0] >= 0.95:
        miss.append(f"within 0.5 % on {100 * f['pick']['within'][0]:.0f} %")
    if not f["pick"]["regret_mean"][0] <= 0.3:
        miss.append(f"mean regret {f['pick']['regret_mean'][0]:.2f} %")
    if not abs(f["err_median"][0]) <= 5.0:
        miss.append(f"error median {f['err_median'][0]:+.1f} %")
    if not f["err_p90"][0] <= 10.0:
        miss.append(f"error p90 {f['err_p90'][0]:.1f} %")
    return miss


def _summary(results: dict) -> list[str]:
    fsr, pr, sc = results["fastsim"], results["predictive"], results["scenario"]
    a = fsr["all"]
    regions = ", ".join(
        f"{n} {100 * f['profiles_followed'][0]:.0f} %" for n, f in fsr.items() if n != "all"
    )
    L = [
        "## Summary",
        "",
        f"- FASTSim's Zoe follows {_ci(a['profiles_followed'])} of the zoe-2022 profiles "
        f"({regions}), and every candidate of {_ci(a['pairs_followed'])} of the pairs.",
        f"- On the {a['pick']['n']} pairs it follows entirely (with ≥ 2 candidates), our eco "
        f"pick is FASTSim's least-energy route on {_ci(a['pick']['agree'])}, within 0.5 % of "
        f"it on {_ci(a['pick']['within'])}; the worst FASTSim regret is "
        f"{a['pick']['regret_max']:.2f} %.",
        f"- Per route, full model / FASTSim: median {_ci(a['ratio_full'], False, 3)} with "
        f"FASTSim as shipped, {_ci(a['ratio_mfull'], False, 3)} with its efficiency table "
        "mirrored to regeneration (the one modelling difference found, §1); predictive / "
        f"FASTSim {_ci(a['ratio_pred'], False, 3)}.",
    ]
    cells = [(veh, name, _targets_met(f)) for (veh, name), f in pr.items()]
    met = [f"{v} {n}" for v, n, m in cells if not m]
    L.append(
        f"- Predictive against full (§2): issue 11's targets are met in {len(met)} of "
        f"{len(cells)} vehicle × region cells"
        + (f" ({', '.join(met)})" if met else "")
        + "; missed: "
        + ("; ".join(f"{v} {n} ({', '.join(m)})" for v, n, m in cells if m) or "none")
        + "."
    )
    L.append(
        f"- Red and green (§3, {sc['pairs']} pairs with travel times within "
        f"{100 * TTT_BAND:.0f} %): median eco saving "
        + ", ".join(f"{c} {sc[c]['saving_median'][0]:.1f} %" for c in CASES)
        + "; median time penalty "
        + ", ".join(f"{c} {sc[c]['penalty_median'][0]:.1f} %" for c in CASES)
        + f"; the eco route changes between all red and all green on "
        f"{_ci(sc['red_green_differ'])} of them."
    )
    return [*L, ""]


def _against_baseline(now: dict, base: dict) -> list[str]:
    L = [
        "## Against the baseline",
        "",
        f"*{base.get('label', '?')}* (commit {base.get('commit', '?')}, "
        f"{base.get('n_pairs', '?')} pairs per region; `docs/validation_baseline.json`).",
        "",
        "| figure | baseline | now |",
        "|---|---|---|",
    ]
    for k, v in now.items():
        b = base.get("figures", {}).get(k, float("nan"))
        L.append(f"| {k} | {b:.3g} | {v:.3g} |")
    return [*L, ""]


def report(
    results: dict,
    *,
    label: str,
    n_pairs: int,
    elapsed_s: float,
    plots: list[str],
    baseline: dict | None = None,
) -> str:
    """The Markdown of ``docs/validation.md`` from the figures of :func:`run`."""
    fsr, pr, sc, pit = (
        results["fastsim"],
        results["predictive"],
        results["scenario"],
        results["pitfalls"],
    )
    L = [
        "# Validation: FASTSim, predictive vs full, red and green signals",
        "",
        f"**{label}** — generated by `python -m benchmarks validation` "
        f"(benchmarks/bench_validation.py) from commit {_git_commit()} on "
        f"{datetime.date.today().isoformat()}, {n_pairs} seeded origin/destination pairs per "
        f"region (seed {SEED}), {elapsed_s / 60:.1f} min on the shared 2-core machine. Every "
        "figure and plot on this page is written by that one command; re-run it to regenerate "
        "them (`--label=TEXT` sets the line above).",
        "",
        "Pairs are points a quarter to three quarters along two random edges, at least "
        f"{MIN_CROW_M:.0f} m apart as the crow flies. Each is routed by `RegionRouter.route` "
        f"(k = {OPTIONS.k}, max_accel {OPTIONS.max_accel_mps2} m/s², signals "
        f"{OPTIONS.signals}, p_red {OPTIONS.p_red}) for every catalogued vehicle; the figures "
        "are over the distinct candidates of each answer (the routes returned). "
        "*Energy* is `energy_kwh` (predictive + accessory, the ranking metric) or "
        "`energy_full_kwh` (full powertrain at the terminals); with expected signals both are "
        "the p_red-weighted mean of the all-red and all-green profiles, and FASTSim's energy "
        "of a route is weighted the same way. Regrets and savings are relative to "
        f"max(|best|, {REGRET_FLOOR_KWH} kWh); per-route errors to max(|reference|, "
        f"{ERROR_FLOOR_KWH} kWh). Brackets are 95 % bootstrap intervals over pairs "
        f"({N_BOOT} resamples, seeded; a pair's routes are resampled together).",
        "",
        *_summary(results),
        *(_against_baseline(headline(results), baseline) if baseline else []),
        "## 1. FASTSim 3's Zoe drives our profiles",
        "",
        "Every signal case's synthesized profile of every zoe-2022 candidate, resampled to "
        "FASTSim's 1 s step, is driven on `fastsim.Vehicle.from_resource"
        f'("{F.ZOE_RESOURCE}")` (FASTSim {_fastsim_version()}), whose battery electrical '
        "energy (accessory included) is compared with ours. A profile is *followed* when "
        "FASTSim meets the trace at every step. Energies are compared only on followed "
        "routes, and the picks only on pairs whose every candidate is followed.",
        "",
        "### The FASTSim pitfalls, each checked",
        "",
        "| pitfall | what goes wrong | handled by | check on a made-up trace | on the routes |",
        "|---|---|---|---|---|",
    ]
    g, s, m = pit["grade"], pit["soc"], pit["trace_miss"]
    all_fs = fsr["all"]
    L.append(
        "| grade by distance | FASTSim charges m·g·grade[i] over step i's distance; a grade "
        "sampled at the 1 s instants misses the height change wherever the grade changes "
        "within a step | each step's grade = the profile's height change over the step's "
        "distance | 37 m grade pieces: road climbs "
        f"{g['profile_climb_m']:.2f} m, instants {g['instant_climb_m']:.2f} m, by distance "
        f"{g['distance_climb_m']:.2f} m, FASTSim charged {g['fastsim_climb_m']:.2f} m "
        f"({'ok' if g['ok'] else 'FAILED'}) | FASTSim's charged climb vs the route's: worst "
        f"{all_fs['climb_err_max_m']:.3f} m over the followed profiles; at the instants it "
        f"would be off by up to {all_fs['instant_climb_err_max_m']:.1f} m (p90 "
        f"{all_fs['instant_climb_err_p90_m']:.1f} m), changing FASTSim's energy by "
        f"{_v(all_fs['instant_err_p90abs'])} (p90 of |·|) and its pick on "
        f"{all_fs['instant_swaps'][0]} of {all_fs['instant_swaps'][1]} pairs |"
    )
    own = (
        f"refuses it ({s['run_from_max_soc_error']})"
        if s["run_from_max_soc_error"]
        else f"{s['run_from_max_soc_kwh']:.3f} kWh"
    )
    L.append(
        f"| initial SOC | `SimDrive.run` starts a BEV at its maximum SOC ({s['max_soc']}), "
        "where the battery takes (almost) no charge and FASTSim refuses the first "
        f"regenerating step | initial SOC {s['soc_start']} and `run_once` (mid-range: from "
        "0.9, the vehicle file's soc_start, a long Andorra descent reaches FASTSim's "
        "charge-power ramp below the maximum and the run is refused) | 2 km at 50 km/h down "
        f"−5 %: from the maximum SOC FASTSim {own}; from {s['soc_start']} "
        f"{s['run_once_kwh']:.3f} kWh, regeneration credited ({'ok' if s['ok'] else 'FAILED'})"
        f" | highest SOC reached on any followed route: {all_fs['soc_max']:.3f} |"
    )
    L.append(
        "| trace misses | after the first step FASTSim cannot meet, it falls behind the trace "
        "and takes the grade from an interpolator that holds the first step's grade: the "
        "elevation is lost | a run with any missed step is flagged not followed; its energy "
        "is not compared | 90 km/h up 25 %, then 2 %: first miss at "
        f"{m['first_miss_s']:.0f} s, FASTSim's grade after it {m['grade_after_miss']} where "
        f"the road's is {m['road_grade_after_miss']}, run flagged: {m['flagged']} "
        f"({'ok' if m['ok'] else 'FAILED'}) | FASTSim's process died on "
        f"{results['fs_process_crashes']} runs (all variants; {all_fs['fs_crashes']} routes' "
        "main run): its trace-miss speed solver can recurse without end on a steep climb. "
        "Every run is made in a worker process, and a crash counts as a miss |"
    )
    hb = pit["hard_brake"]
    L.append(
        "| braking beyond the motor | FASTSim 3.1 refuses a step that brakes harder than its "
        "motor regenerates (100 kW) instead of sending the rest to the friction brakes | such "
        "a run is not followed (and its energy not compared) | 90 km/h to rest at 4 m/s² on "
        f"level road: “{hb['error']}” ({'ok' if hb['ok'] else 'FAILED'}) | runs refused: "
        f"{all_fs['fs_errors']}"
        + "".join(f"; {n}× “{m}”" for m, n in all_fs["fs_error_kinds"])
        + " |"
    )
    if "step_1s_vs_01s" in all_fs:
        med, p90, worst, n = all_fs["step_1s_vs_01s"]
        L += [
            "",
            f"The 1 s step against FASTSim at the profiles' own 0.1 s step (the {n} routes of "
            f"the first {FINE_PAIRS} pairs per region that FASTSim follows at both steps), "
            f"(E_1s − E_0.1s): median {med:+.2f} %, p90 of |·| {p90:.2f} %, worst "
            f"{worst:.2f} % (relative to max(|E|, {ERROR_FLOOR_KWH} kWh)).",
        ]
    if "validation_grade.png" in plots:
        L += ["", "![heights FASTSim charges](validation_grade.png)"]
    L += [
        "",
        "### Results",
        "",
        "| region | pairs | candidates / profiles | profiles followed | pairs with every "
        "candidate followed | our eco pick = FASTSim's | within 0.5 % | FASTSim regret when "
        "not: mean (n) | worst | full-model pick = FASTSim's | our eco pick = mirrored "
        "FASTSim's |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, f in fsr.items():
        p, pf, pm = f["pick"], f["pick_full"], f["pick_mirror"]
        L.append(
            f"| {name} | {f['pairs']} | {f['candidates']} / {f['profiles']} | "
            f"{_ci(f['profiles_followed'])} | {_ci(f['pairs_followed'])} | "
            f"{_ci(p['agree'])} of {p['n']} | {_ci(p['within'])} | "
            f"{_v(p['regret_when_mean'], 2)} ({p['regret_when_n']}) | {p['regret_max']:.2f} % | "
            f"{_ci(pf['agree'])} | {_ci(pm['agree'])} of {pm['n']} |"
        )
    rg = pit["regen_table"]
    L += [
        "",
        "Per route, on the followed routes: ours / FASTSim where FASTSim's energy is at least "
        f"{RATIO_MIN_KWH} kWh (median, p10, p90), and (ours − FASTSim) / max(|FASTSim|, "
        f"{ERROR_FLOOR_KWH} kWh) over every followed route (median, p90 of |·|). *Shipped*: "
        "FASTSim's Zoe as it comes. *Mirrored*: the same with its motor efficiency table "
        "mirrored to negative power. FASTSim 3.1 looks a table whose grid starts at zero up at "
        "max(P/P_max, 0) (`ElectricMachine::solve`, fastsim-core "
        "`vehicle/powertrain/electric_machine.rs`), so every regenerating step gets the "
        "zero-power efficiency, 0.84 for the Zoe, whatever its power; our full model reads "
        "the table at |P|. Mirroring removes that one difference: on 2 km at 50 km/h down "
        f"−8 % our full model gives {rg['ours_kwh']:.3f} kWh, FASTSim shipped "
        f"{rg['shipped_kwh']:.3f}, mirrored {rg['mirrored_kwh']:.3f} "
        f"({'within 1 %' if rg['ok'] else 'NOT within 1 %'}).",
        "",
        "| region | FASTSim | routes | predictive / FASTSim: median | p10 | p90 | full / "
        "FASTSim: median | p10 | p90 | predictive error: median | p90 abs | full error: median "
        "| p90 abs |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, f in fsr.items():
        for variant, pre in (("shipped", ""), ("mirrored", "m")):
            pr_, fu = f"{pre}pred", f"{pre}full"
            L.append(
                f"| {name} | {variant} | {f[f'ratio_{pr_}_n']} | "
                f"{_ci(f[f'ratio_{pr_}'], False, 3)} | {_ci(f[f'ratio_{pr_}_p10'], False, 3)} | "
                f"{_ci(f[f'ratio_{pr_}_p90'], False, 3)} | {_ci(f[f'ratio_{fu}'], False, 3)} | "
                f"{_ci(f[f'ratio_{fu}_p10'], False, 3)} | {_ci(f[f'ratio_{fu}_p90'], False, 3)} | "
                f"{_v(f[f'err_{pr_}'])} | {_v(f[f'err_{pr_}_p90abs'])} | {_v(f[f'err_{fu}'])} | "
                f"{_v(f[f'err_{fu}_p90abs'])} |"
            )
    L += [
        "",
        "Our own feasibility flag against FASTSim (candidates; ours includes the motor's "
        "torque limit, 245 N·m for the Zoe, which FASTSim does not model: it limits power "
        "only): "
        + "; ".join(
            f"{name}: {f['ours_infeasible']} of {f['candidates']} flagged infeasible by us "
            f"({f['ours_infeasible_fs_followed']} of them followed by FASTSim), "
            f"{f['ours_feasible_fs_missed']} feasible by us but missed by FASTSim"
            + (
                f", {f['fs_errors']} refused by FASTSim ("
                + "; ".join(f"{n}× “{m}”" for m, n in f["fs_error_kinds"])
                + ")"
                if f["fs_errors"]
                else ""
            )
            + (f", {f['fs_crashes']} on which FASTSim crashed" if f["fs_crashes"] else "")
            for name, f in fsr.items()
            if name != "all"
        )
        + ".",
        "",
        "![FASTSim against ours](validation_fastsim.png)",
        "",
        "## 2. Predictive (ranking) energy against the full model",
        "",
        "Over each answer's distinct candidates: the share of pairs (with at least two "
        "candidates) where the predictive pick's full-model energy is within 0.5 % of the "
        "least full-model energy, its regret, and the per-route error (predictive − full) / "
        f"max(|full|, {ERROR_FLOOR_KWH} kWh). Issue 11's targets: within 0.5 % on ≥ 95 % of "
        "pairs, mean regret ≤ 0.3 %, error median within ±5 %, p90 ≤ 10 %.",
        "",
        "| vehicle | region | pairs ≥ 2 candidates | pick within 0.5 % | mean regret | worst "
        "| error median | error p90 | p90 of |error| | predictive / full median | routes "
        "infeasible (ours) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (veh, name), f in pr.items():
        p = f["pick"]
        L.append(
            f"| {veh} | {name} | {p['n']} | {_ci(p['within'])} | {_v(p['regret_mean'], 2)} | "
            f"{p['regret_max']:.2f} % | {_v(f['err_median'])} | {_v(f['err_p90'])} | "
            f"{_v(f['err_p90abs'])} | {_ci(f['ratio_median'], False, 3)} | "
            f"{f['infeasible']} / {f['routes']} |"
        )
    L += [
        "",
        "![predictive against full](validation_predictive.png)",
        "",
        "## 3. Red and green: the thesis's three-route scenario (§2.8)",
        "",
        "The thesis bounds each route by two edge cases, every signal red and every signal "
        "green, on three routes of equal ~10 min travel time (docs/model.md §5). Here: the "
        f"{SCENARIO_VEHICLE} pairs whose candidates' expected travel times are within "
        f"{100 * TTT_BAND:.0f} % of each other; every candidate is evaluated all red and all "
        "green (`evaluate_path`, the router's own synthesis) beside its expected figures. In "
        "each case the eco route is the least energy, the fastest the least travel time; the "
        "saving is relative to max(|E_fastest|, 0.1 kWh).",
        "",
        "| signals | pairs | eco saving: median | p90 | time penalty: median | p90 | "
        "eco = fastest |",
        "|---|---|---|---|---|---|---|",
    ]
    for case in CASES:
        f = sc[case]
        L.append(
            f"| {case} | {sc['pairs']} | {_v(f['saving_median'])} | {_v(f['saving_p90'])} | "
            f"{_v(f['penalty_median'])} | {_v(f['penalty_p90'])} | {_ci(f['eco_is_fastest'])} |"
        )
    by_region = ", ".join(f"{k} {v}" for k, v in results["scenario_by_region"].items())
    L += [
        "",
        f"Pairs by region: {by_region}. The eco route differs between all red and all green on "
        f"{_ci(sc['red_green_differ'])} of the pairs. On the {sc['signal_pairs']} pairs where "
        "signals change the eco route's energy at all, the all-green eco energy is "
        f"{_ci(sc['green_over_red'], False, 3)} × the all-red one (median).",
        "",
        "![red and green](validation_redgreen.png)",
        "",
        "## Regenerating",
        "",
        "`python -m benchmarks validation` rewrites this page, its plots and "
        '`docs/validation.json` (its headline figures); `--label="..."` sets the label line, '
        "`--out=DIR` writes elsewhere. `--save-baseline` also keeps the headline figures as "
        "`docs/validation_baseline.json`; every later run adds an *Against the baseline* table "
        "to this page. `python -m benchmarks validation --quick --out=/tmp/v` is the test "
        f"suite's {QUICK_PAIRS}-pair run (tests/test_validation_quick.py, which holds the "
        "bounds it must stay within).",
        "",
    ]
    return "\n".join(L)


def _fastsim_version() -> str:
    import fastsim

    return str(getattr(fastsim, "__version__", "?"))


# ---------------------------------------------------------------------------- entry points
def run(n_pairs: int, *, fine: bool, log=print) -> tuple[dict, dict]:
    """Collect the answers of every region and compute every figure. Returns (results, data)."""
    log("  pitfall checks", flush=True)
    pitfalls = F.pitfall_checks()
    worst: dict = {}
    with F.Worker() as fs:
        data = {
            name: collect(name, n_pairs, fs, fine=fine, worst=worst, log=log) for name in REGIONS
        }
        crashes = fs.crashes
    zoe = {name: data[name][FASTSIM_VEHICLE] for name in REGIONS}
    fsr = {name: fastsim_figures(ans) for name, ans in zoe.items()}
    fsr["all"] = fastsim_figures([a for ans in zoe.values() for a in ans])
    pr = {(veh, name): predictive_figures(data[name][veh]) for veh in VEHICLES for name in REGIONS}
    rows = [r for name in REGIONS for r in scenario_rows(data[name][SCENARIO_VEHICLE])]
    results = {
        "pitfalls": pitfalls,
        "fastsim": fsr,
        "predictive": pr,
        "scenario": scenario_figures(rows),
        "scenario_by_region": {n: sum(r["region"] == n for r in rows) for n in REGIONS},
        "scenario_rows": rows,
        "worst_instant": worst,
        "fs_process_crashes": crashes,
    }
    return results, data


def main(argv: list[str] | None = None) -> dict:
    """``--quick``: :data:`QUICK_PAIRS` pairs per region, written only with ``--out``."""
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    out = next((Path(a.removeprefix("--out=")) for a in argv if a.startswith("--out=")), None)
    label = next((a.removeprefix("--label=") for a in argv if a.startswith("--label=")), None)
    n_pairs = QUICK_PAIRS if quick else N_PAIRS
    if out is None and not quick:
        out = DOCS
    t0 = time.perf_counter()
    results, data = run(n_pairs, fine=not quick)
    plots = []
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        plots = _plots(data, results, out)
        name = _grade_plot(results["worst_instant"], out)
        plots += [name] if name else []
    elapsed = time.perf_counter() - t0
    label = label or ("quick run" if quick else f"commit {_git_commit()}")
    save_baseline = "--save-baseline" in argv
    base_path = None if out is None else out / "validation_baseline.json"
    baseline = None
    if base_path is not None and base_path.exists() and not save_baseline:
        baseline = json.loads(base_path.read_text())
    text = report(
        results, label=label, n_pairs=n_pairs, elapsed_s=elapsed, plots=plots, baseline=baseline
    )
    if out is not None:
        from benchmarks.bench_soc_fastsim import keep_section

        (out / "validation.md").write_text(keep_section(out / "validation.md", text))
        record = {
            "label": label,
            "commit": _git_commit(),
            "n_pairs": n_pairs,
            "figures": headline(results),
        }
        (out / "validation.json").write_text(json.dumps(record, indent=1) + "\n")
        if save_baseline:
            base_path.write_text(json.dumps(record, indent=1) + "\n")
    print(text)
    results["elapsed_s"] = elapsed
    results["plots"] = plots
    return results


if __name__ == "__main__":
    main()

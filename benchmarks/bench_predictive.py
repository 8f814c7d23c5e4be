"""Does the ranking energy pick what the full model picks? (issue 11, item 2)

``python -m benchmarks predictive [--quick] [--seed=N] [--pairs=N] [--part=NAME ...]``
prints, per vehicle and region (Andorra, Monaco, Helsinki), over the distinct
candidates of each answer of ``RegionRouter.route`` (k = 3, max_accel 2.5 m/s²,
signals expected; seeded origin/destination pairs at mid-edge points, at least
300 m apart, :func:`benchmarks.bench_route.pairs_in_band`):

* *pick within 0.5 %*: the share of pairs whose least-``energy_kwh`` candidate (the
  predictive ranking) has a full-model energy (``energy_full_kwh``) within 0.5 % of the
  candidates' least, relative to max(|least|, 0.1 kWh); the mean and worst *regret*
  (that excess); targets ≥ 95 % and mean ≤ 0.3 %;
* *error*: per candidate, (predictive − full) / max(|full|, 0.25 kWh), median (target
  within ±5 %) and p90 (target ≤ 10 %); and the share of candidates the full model
  flags infeasible (profiles beyond the vehicle's power inflate both models).

Parts: ``main`` (each vehicle's own form, the loss form, and the thesis's form as the
baseline, each on its own answers), ``variants`` (the candidate pools of the loss
form's answers, every candidate evaluated, re-priced by each predictive variant tried:
the variants share the candidates and differ in pick and error only) and ``public``
(bolt-2017's coefficients fitted from public-style figures alone, as if it were new:
:func:`public_recipe`). The forms were chosen on seed 1 (``--seed=1``); the default
seed 2 is the fresh report (docs/energy.md).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from contextlib import contextmanager

import numpy as np
from scipy.optimize import lsq_linear

from app.energy import (
    evaluate,
    list_vehicles,
    load_cycle,
    load_vehicle,
    run_powertrain,
    tractive_power_w,
    with_predictive_form,
)
from app.energy.fit import (
    Measurement,
    default_regen_cap_w,
    fit_loss_form,
    fit_loss_form_to_measurements,
    steady_measurement,
    training_steps,
)
from app.energy.predictive import (
    eta_cruise,
    loss_form_terms,
    predictive_traction_w,
    vehicle_state,
)
from app.energy.vehicle import Vehicle
from app.graph import load_region
from app.routing import router as P
from benchmarks.bench_route import pairs_in_band

REGIONS = ("andorra", "monaco", "helsinki")
OPTIONS = P.RouteOptions(k=3, max_accel_mps2=2.5, signals="expected")
REPORT_SEED = 2
TUNE_SEED = 1
J_PER_KWH = 3.6e6
REGRET_FLOOR_J = 0.1 * J_PER_KWH
ERROR_FLOOR_J = 0.25 * J_PER_KWH
TARGETS = {
    "within_pct": 95.0,
    "mean_regret_pct": 0.3,
    "median_abs_err_pct": 5.0,
    "p90_err_pct": 10.0,
}


@dataclasses.dataclass
class Candidate:
    """One distinct candidate of an answer: its energies (J) and its steps per signal case
    (weight, dt, v, a, grade), for re-pricing by other predictive forms."""

    edges: tuple[int, ...]
    energy_j: float
    full_j: float
    feasible: bool
    cases: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


def _cases(ev: P.EvaluatedRoute) -> list:
    out = []
    for weight, sections, _ in ev.case_sections:
        parts = []
        for s in sections:
            st = s.batch._steps
            sl = slice(s.i0, s.i1)
            parts.append((st.dt_s[sl], st.v_mps[sl], st.a_mps2[sl], st.grade[sl]))
        out.append((weight, *(np.concatenate(c) for c in zip(*parts, strict=True))))
    return out


@contextmanager
def _pools(sink: list):
    """Capture every candidate the router evaluates for an answer (not only those returned)."""
    orig = P.select_routes

    def select(evaluated, k, *region, **kwargs):
        sink.append(list(evaluated))
        return orig(evaluated, k, *region, **kwargs)

    P.select_routes = select
    try:
        yield
    finally:
        P.select_routes = orig


def answers(rr: P.RegionRouter, vehicle: Vehicle, pairs: list, *, pool: bool = False) -> list:
    """Per pair, the distinct candidates of ``rr.route``'s answer (every candidate
    evaluated if ``pool``), as :class:`Candidate` lists; pairs without a route skipped."""
    out = []
    for o, d, _ in pairs:
        sink: list = []
        try:
            with _pools(sink):
                chosen, _ = rr.route(rr.snap(*o), rr.snap(*d), vehicle, OPTIONS)
        except P.RouteNotFoundError:
            continue
        evs = sink[-1] if pool else chosen
        distinct: dict[tuple[int, ...], Candidate] = {}
        for ev in evs:
            if not np.isfinite(ev.energy_full_j):
                rr.complete(ev)
            key = tuple(ev.edges)
            if key not in distinct:
                distinct[key] = Candidate(key, ev.energy_j, ev.energy_full_j, ev.feasible,
                                          _cases(ev) if pool else [])  # fmt: skip
        out.append(list(distinct.values()))
    return out


def score(per_pair: list[tuple[np.ndarray, np.ndarray]], infeasible: float = np.nan) -> dict:
    """The benchmark's figures from (predictive J, full J) arrays, one pair per entry."""
    regrets, errors = [], []
    for pred, full in per_pair:
        best = full.min()
        regrets.append((full[np.argmin(pred)] - best) / max(abs(best), REGRET_FLOOR_J))
        errors.append((pred - full) / np.maximum(np.abs(full), ERROR_FLOOR_J))
    r = np.array(regrets)
    e = np.concatenate(errors) if errors else np.zeros(0)
    return {
        "pairs": r.size,
        "routes": e.size,
        "within_pct": 100.0 * float(np.mean(r <= 0.005)),
        "mean_regret_pct": 100.0 * float(r.mean()),
        "worst_regret_pct": 100.0 * float(r.max()),
        "median_err_pct": 100.0 * float(np.median(e)),
        "p10_err_pct": 100.0 * float(np.percentile(e, 10)),
        "p90_err_pct": 100.0 * float(np.percentile(e, 90)),
        "infeasible_pct": 100.0 * infeasible,
    }


def meets(s: dict) -> bool:
    return (s["within_pct"] >= TARGETS["within_pct"]
            and s["mean_regret_pct"] <= TARGETS["mean_regret_pct"]
            and abs(s["median_err_pct"]) <= TARGETS["median_abs_err_pct"]
            and s["p90_err_pct"] <= TARGETS["p90_err_pct"])  # fmt: skip


def score_answers(cands: list[list[Candidate]]) -> dict:
    per_pair = [(np.array([c.energy_j for c in cs]), np.array([c.full_j for c in cs]))
                for cs in cands]  # fmt: skip
    infeasible = float(np.mean([not c.feasible for cs in cands for c in cs]))
    return score(per_pair, infeasible)


HEADER = ("| vehicle | region | form | pairs | routes | pick within 0.5 % | mean regret | worst "
          "| error median | p10 | p90 | infeasible | targets |")  # fmt: skip


def row(vehicle: str, region: str, form: str, s: dict) -> str:
    return (
        f"| {vehicle} | {region} | {form} | {s['pairs']} | {s['routes']} | "
        f"{s['within_pct']:.0f} % | {s['mean_regret_pct']:.2f} % | {s['worst_regret_pct']:.2f} % | "
        f"{s['median_err_pct']:+.1f} % | {s['p10_err_pct']:+.1f} % | {s['p90_err_pct']:+.1f} % | "
        f"{s['infeasible_pct']:.0f} % | {'met' if meets(s) else 'not met'} |"
    )


def _print_header() -> None:
    print(HEADER)
    print("|---" * (HEADER.count("|") - 1) + "|")


# ----------------------------------------------------------------------------- parts
def part_main(seed: int, n: int, routers: dict, opts: dict) -> list[dict]:
    print(f"\n## Predictive pick vs full model (seed {seed}, {n} pairs per region)\n")
    _print_header()
    out = []
    for region in REGIONS:
        rr = routers[region]
        pairs = pairs_in_band(rr.source, np.random.default_rng(seed), n)
        for name in list_vehicles():
            veh = load_vehicle(name)
            for form in dict.fromkeys((veh.predictive.form, "thesis")):  # the file's first
                s = score_answers(answers(rr, with_predictive_form(veh, form), pairs))
                out.append({"vehicle": name, "region": region, "form": form, **s})
                print(row(name, region, form, s), flush=True)
    return out


def _thesis_fn(veh: Vehicle) -> Callable:
    c = veh.predictive.as_form("thesis")
    return lambda v, a, g, p: predictive_traction_w(p, v, a, c)


def _additive_cruise_fn(veh: Vehicle) -> Callable:
    """The issue's suggestion taken literally: the thesis's ratios while accelerating and
    decelerating, and while cruising the level-road loss ``P_level(v)·(1/η_cruise − 1)``
    added to the traction power instead of a ratio applied to it."""
    c = veh.predictive.as_form("thesis")

    def fn(v, a, g, p):
        st = vehicle_state(a, c.accel_deadband_mps2)
        loss = tractive_power_w(v, 0.0, 0.0, veh.glider) * (1.0 / eta_cruise(v, c) - 1.0)
        eta = np.where(st > 0, c.eta_accel, c.eta_decel)
        return np.where(st == 0, p + np.where(v > 0, loss, 0.0), np.where(p > 0, p / eta, p * eta))

    return fn


def _loss_variant(terms: tuple[int, ...], *, cap: bool) -> Callable[[Vehicle], Callable]:
    """The loss form restricted to some of its terms (indices into loss_form_terms: 0/1 the
    propelling/regenerated power, 2 constant, 3 speed, 4 force²), fitted like the
    catalogue's (:func:`fit_loss_form`'s data), with or without the regeneration cap."""

    def make(veh: Vehicle) -> Callable:
        st = training_steps()
        cap_w = default_regen_cap_w(veh) if cap else np.inf
        p = tractive_power_w(st.v_mps, st.a_mps2, st.grade, veh.glider)
        f = np.divide(p, st.v_mps, out=np.zeros_like(p), where=st.v_mps > 0)
        tr = run_powertrain(st.v_mps, f, veh)
        keep = ~(tr.over_motor | tr.over_battery)
        x = np.column_stack(loss_form_terms(p, st.v_mps, cap_w))[keep][:, list(terms)]
        w = np.sqrt(st.dt_s[keep])
        lo = [(1.0, 0.5, 0, 0, 0)[i] for i in terms]
        hi = [(2.0, 1.0, np.inf, np.inf, np.inf)[i] for i in terms]
        y = (tr.terminal_w - veh.accessory_w)[keep]
        coef = lsq_linear(x * w[:, None], y * w, bounds=(lo, hi)).x

        def fn(v, a, g, pw):
            return np.column_stack(loss_form_terms(pw, v, cap_w))[:, list(terms)] @ coef

        return fn

    return make


VARIANTS: dict[str, Callable[[Vehicle], Callable]] = {
    "thesis (file coefficients)": _thesis_fn,
    "thesis ratios, additive cruise loss": _additive_cruise_fn,
    "Willans: P/η_p, η_r·P, l0 + l1·v": _loss_variant((0, 1, 2, 3), cap=False),
    "Willans + k·F²": _loss_variant((0, 1, 2, 3, 4), cap=False),
    "Willans, regen cap": _loss_variant((0, 1, 2, 3), cap=True),
    "Willans + k·F², regen cap, no l1": _loss_variant((0, 1, 2, 4), cap=True),
    "loss form (Willans + k·F², regen cap)": _loss_variant((0, 1, 2, 3, 4), cap=True),
}


def _reprice(cands: list[list[Candidate]], veh: Vehicle, fn: Callable) -> dict:
    per_pair = []
    for cs in cands:
        pred = []
        for c in cs:
            e = 0.0
            for w, dt, v, a, g in c.cases:
                p = tractive_power_w(v, a, g, veh.glider)
                e += w * float(fn(v, a, g, p) @ dt + veh.accessory_w * dt.sum())
            pred.append(e)
        per_pair.append((np.array(pred), np.array([c.full_j for c in cs])))
    return score(per_pair, float(np.mean([not c.feasible for cs in cands for c in cs])))


def part_variants(seed: int, n: int, routers: dict, opts: dict) -> None:
    print(f"\n## Variants re-pricing the loss form's candidate pools (seed {seed}, {n} pairs)\n")
    _print_header()
    for region in REGIONS:
        rr = routers[region]
        pairs = pairs_in_band(rr.source, np.random.default_rng(seed), n)
        for name in list_vehicles():
            veh = load_vehicle(name)
            cands = answers(rr, veh, pairs, pool=True)
            for label, make in VARIANTS.items():
                print(row(name, region, label, _reprice(cands, veh, make(veh))), flush=True)


def peak_efficiency(vehicle: Vehicle) -> float:
    """The full model's best traction efficiency (wheel / terminal) within the motor's
    envelope: the stand-in for a published peak drivetrain efficiency."""
    v, f = np.meshgrid(np.linspace(2.0, 40.0, 200), np.linspace(50.0, 6000.0, 200))
    v, f = v.ravel(), f.ravel()
    tr = run_powertrain(v, f, vehicle)
    eff = f * v / (tr.terminal_w - vehicle.accessory_w)
    return float(eff[~tr.over_motor].max())


PUBLIC_SPEEDS_KPH = (30.0, 60.0, 90.0)
PUBLIC_GRADES = (0.0, 0.06)
"""Constant-speed figures on level road and on a 6 % grade, as ANL's D3 tests give them
(the thesis validated its Leaf on D3's 0 % and 6 % series, Fig. 2.11)."""
RECIPES = ("cycles", "cycles+steady", "cycles+steady+grade")


def public_figures(vehicle: Vehicle) -> dict:
    """What a user would look up for a new vehicle, here read off ``vehicle``'s full model
    as if published: DC traction energy on UDDS and HWFET (battery energy minus the
    accessory's), DC traction power at constant speeds on level road (ANL D3 style), and
    the peak drivetrain efficiency."""
    cycles = []
    for name in ("udds", "hwfet"):
        r = evaluate(load_cycle(name), vehicle)
        cycles.append((name, r.traction_terminal_j))
    steady = []
    for grade in PUBLIC_GRADES:
        for kph in PUBLIC_SPEEDS_KPH:
            v = np.array([kph / 3.6])
            f = tractive_power_w(v, 0.0, grade, vehicle.glider) / v
            w = float(run_powertrain(v, f, vehicle).terminal_w[0] - vehicle.accessory_w)
            steady.append((kph, grade, w))
    return {"cycles": cycles, "steady": steady, "peak_efficiency": peak_efficiency(vehicle)}


def public_recipe(vehicle: Vehicle, recipe: str) -> Vehicle:
    """``vehicle`` with its loss form fitted from :func:`public_figures` alone (docs/energy.md),
    named ``<name>:public-<recipe>``:

    * ``"cycles"``: UDDS and HWFET energies; η_propel = η_regen = the peak efficiency and
      k = 0 held, l0 and l1 fitted (two figures, two coefficients);
    * ``"cycles+steady"``: also the level constant-speed powers, which fit k too;
    * ``"cycles+steady+grade"``: also the 6 % constant-speed powers; all five fitted.
    """
    fig = public_figures(vehicle)
    ms = [Measurement(load_cycle(name), j, name) for name, j in fig["cycles"]]
    eta = fig["peak_efficiency"]
    if recipe not in RECIPES:
        msg = f"recipe must be one of {', '.join(RECIPES)}, got {recipe!r}"
        raise ValueError(msg)
    fixed = {"eta_propel": eta, "eta_regen": eta}
    if recipe == "cycles":
        fixed["loss_force_w_per_n2"] = 0.0
    if recipe == "cycles+steady+grade":
        fixed = {}
    grades = (0.0,) if recipe == "cycles+steady" else PUBLIC_GRADES
    if recipe != "cycles":
        ms += [steady_measurement(kph / 3.6, g, w) for kph, g, w in fig["steady"] if g in grades]
    pred = fit_loss_form_to_measurements(vehicle, ms, fixed=fixed)
    return dataclasses.replace(vehicle, name=f"{vehicle.name}:public-{recipe}", predictive=pred)


PUBLIC_VEHICLE = "bolt-2017"


def part_public(seed: int, n: int, routers: dict, opts: dict) -> None:
    name = opts.get("vehicle", PUBLIC_VEHICLE)
    veh = load_vehicle(name)
    print(f"\n## {name} as if new: fitted from public-style figures (seed {seed})\n")
    fits = {"full-model fit (the file's)": fit_loss_form(veh)}
    for recipe in RECIPES:
        fits[f"public: {recipe}"] = public_recipe(veh, recipe).predictive
    for label, c in fits.items():
        print(f"- {label}: η_propel {c.eta_propel:.4f}, η_regen {c.eta_regen:.4f}, "
              f"l0 {c.loss_const_w:.1f} W, l1 {c.loss_speed_w_s_per_m:.2f} W·s/m, "
              f"k {c.loss_force_w_per_n2:.3e} W/N²")  # fmt: skip
    print()
    _print_header()
    for region in REGIONS:
        rr = routers[region]
        pairs = pairs_in_band(rr.source, np.random.default_rng(seed), n)
        for recipe in RECIPES:
            s = score_answers(answers(rr, public_recipe(veh, recipe), pairs))
            print(row(name, region, f"public: {recipe}", s), flush=True)


PARTS = {"main": part_main, "variants": part_variants, "public": part_public}


def main(argv: list[str] | None = None) -> None:
    """``--quick``: 6 pairs per region; ``--pairs=N`` (default 25), ``--seed=N`` (default
    2, the fresh report; 1 is the seed the form was chosen on), ``--part=NAME``
    (repeatable; default all: main, variants, public), ``--vehicle=NAME`` (the public
    part's vehicle, default bolt-2017)."""
    argv = sys.argv[1:] if argv is None else argv
    opts = dict(a.removeprefix("--").split("=", 1) for a in argv if "=" in a)
    n = 6 if "--quick" in argv else int(opts.get("pairs", 25))
    seed = int(opts.get("seed", REPORT_SEED))
    chosen = [a.removeprefix("--part=") for a in argv if a.startswith("--part=")] or list(PARTS)
    unknown = sorted(set(chosen) - set(PARTS))
    if unknown:
        msg = f"unknown part(s) {unknown}; available: {', '.join(PARTS)}"
        raise SystemExit(msg)
    routers = {region: P.RegionRouter(load_region(region)) for region in REGIONS}
    for name in chosen:
        PARTS[name](seed, n, routers, opts)


if __name__ == "__main__":
    main()

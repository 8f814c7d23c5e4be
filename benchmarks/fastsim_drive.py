"""Drive a synthesized :class:`~app.profile.SpeedProfile` on FASTSim 3's Renault Zoe.

FASTSim 3.1 (``fastsim.SimDrive``) is the independent simulator of the validation
(``benchmarks/bench_validation.py``). Three of its behaviours would silently bias the
comparison; this module handles each, and :func:`pitfall_checks` shows each handled:

1. **Grade by distance.** FASTSim charges ``m·g·grade[i]`` over the distance of step i
   (``(v[i-1] + v[i])/2 · dt``). A profile's grade sampled at the 1 s instants gives the
   wrong height change wherever the grade changes within a step (on Andorra, heights off
   by tens of metres at a route's end). :func:`resample` gives each step the profile's
   height change over the step's distance, so FASTSim's climb is the route's, exactly.
2. **Initial state of charge.** ``SimDrive.run`` starts a BEV at its maximum SOC, where
   the battery accepts (almost) no charge and FASTSim refuses the first regenerating step.
   :func:`drive` sets the initial SOC (:data:`SOC_START`) and calls ``run_once``.
3. **Trace misses.** Where the trace asks for more power than the Zoe has, FASTSim drives
   slower, falls behind, and from then on takes the grade from an interpolator that, for a
   cycle whose grade varies, holds the first step's grade: the elevation is lost and the
   energy no longer belongs to the route. A missed run is flagged (``followed=False``) and
   its energy is not compared.

Two more behaviours end a run early. FASTSim 3.1 refuses a step that brakes harder than
its motor regenerates (100 kW for the Zoe) rather than sending the rest to the friction
brakes (``edrv charge power ... exceeds current max charge power``); such a run is not
followed. And on some steep climbs its trace-miss speed solver recurses without end and
the process dies of a segmentation fault (Andorra: a 24 % grade at 70 km/h); :class:`Worker`
runs FASTSim in its own process and records such a run as a crash (not followed).

One modelling difference is not a pitfall but is worth isolating: FASTSim 3.1 gives every
regenerating step the efficiency of its table's zero-power end, where our full model reads
the table at the regenerated power; ``regen_table="mirrored"`` runs FASTSim with the table
mirrored to negative power, which removes that one difference.
"""

from __future__ import annotations

import copy
import functools
import os
import pickle
import selectors
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.energy import evaluate, load_vehicle
from app.profile import SpeedProfile

ZOE_RESOURCE = "2022_Renault_Zoe_ZE50_R135.yaml"
STEP_S = 1.0
"""FASTSim's time step: the 1 Hz of its drive cycles (a 0.1 s step is compared in the doc)."""
SOC_START = 0.5
"""Initial SOC of every run: mid-range, room to regenerate. (From 0.9, ``zoe-2022.yaml``'s
``soc_start``, a long Andorra descent climbs into FASTSim's charge-power ramp below the
maximum SOC and FASTSim refuses the run.)"""
FASTSIM_G_MPS2 = 9.8
"""FASTSim 3.1's gravity (its ascent power over m·grade·v; ours is 9.80665, 0.07 % more)."""
PIECE_M = 37.0
"""Grade piece length of the grade check's road (Andorra's DEM pieces are 25–50 m)."""


@dataclass(frozen=True)
class Trace:
    """A profile resampled for FASTSim: times, speeds and step grades, with the step
    distances FASTSim will integrate and the heights they are meant to climb."""

    t_s: np.ndarray
    v_mps: np.ndarray
    grade: np.ndarray  # grade[i] applies to the step from sample i-1 to i (grade[0] unused)
    step_m: np.ndarray  # (v[i-1] + v[i])/2 · dt for i >= 1
    height_m: np.ndarray  # the profile's height at each sample, above its start

    @property
    def climb_m(self) -> float:
        """Height change FASTSim will charge: Σ grade[i] · step[i]."""
        return float(np.sum(self.grade[1:] * self.step_m))


@dataclass(frozen=True)
class Run:
    """One FASTSim run of a trace (energies in J)."""

    energy_j: float  # battery electrical energy out, accessory included
    followed: bool  # FASTSim met the trace at every step
    ascent_j: float  # FASTSim's grade work, m·g·Σ grade·step
    mass_kg: float
    distance_m: float  # achieved distance
    trace_distance_m: float
    first_miss_s: float  # time of the first missed step (NaN if followed)
    soc_max: float  # highest SOC of the run
    error: str = ""  # FASTSim refused the run (then energy is NaN)
    soc: tuple[float, ...] = ()  # FASTSim's SOC at each step (with history), of its capacity


def profile_heights(profile: SpeedProfile) -> np.ndarray:
    """Height above the start at each sample, m: the profile's own ``elevation_m``, else
    its grade integrated over distance (``sin β = g/√(1+g²)`` per step, mean grade)."""
    if profile.elevation_m is not None:
        return profile.elevation_m - profile.elevation_m[0]
    g = 0.5 * (profile.grade[1:] + profile.grade[:-1])
    dh = np.diff(profile.x_m) * g / np.sqrt(1.0 + g * g)
    return np.concatenate(([0.0], np.cumsum(dh)))


def resample(profile: SpeedProfile, step_s: float = STEP_S, *, grade_by: str = "distance") -> Trace:
    """The profile at ``step_s`` instants (and its last sample), for FASTSim.

    ``grade_by="distance"`` (what the validation uses): each step's grade is the
    profile's height change over the step's distance. FASTSim's distance (trapezoidal,
    from the resampled speeds) differs from the profile's by the resampling; it is mapped
    onto the profile's proportionally, so the whole route's climb is reached at its end.
    ``grade_by="instant"``: the grade at the step's end instant (pitfall 1, for the check).
    """
    if grade_by not in ("distance", "instant"):
        msg = f"grade_by must be 'distance' or 'instant', got {grade_by!r}"
        raise ValueError(msg)
    t0, t_end = float(profile.t_s[0]), float(profile.t_s[-1])
    t = np.arange(t0, t_end, step_s)
    if t_end - t[-1] > 1e-6:
        t = np.append(t, t_end)
    v = np.interp(t, profile.t_s, profile.v_mps)
    step_m = 0.5 * (v[1:] + v[:-1]) * np.diff(t)
    s = np.concatenate(([0.0], np.cumsum(step_m)))
    x = profile.x_m - profile.x_m[0]
    h_prof = profile_heights(profile)
    scale = x[-1] / s[-1] if s[-1] > 0 else 1.0
    h = np.interp(s * scale, x, h_prof)
    if grade_by == "distance":
        g_step = np.divide(np.diff(h), step_m, out=np.zeros_like(step_m), where=step_m > 1e-9)
    else:
        g_step = np.interp(t[1:], profile.t_s, profile.grade)
    grade = np.concatenate((g_step[:1], g_step)) if g_step.size else np.zeros(1)
    return Trace(t_s=t, v_mps=v, grade=grade, step_m=step_m, height_m=h)


@functools.cache
def _vehicle_dict() -> dict:
    import fastsim

    return fastsim.Vehicle.from_resource(ZOE_RESOURCE).to_dict()


@functools.cache
def _vehicle(soc_start: float | None, regen_table: str = "shipped", history: bool = True):
    import fastsim

    d = copy.deepcopy(_vehicle_dict())
    if soc_start is not None:
        d["pt_type"]["BEV"]["res"]["state"]["soc"] = soc_start
    if regen_table == "mirrored":
        _mirror_efficiency_table(d["pt_type"]["BEV"]["em"]["eff_interp_achieved"])
    elif regen_table != "shipped":
        msg = f"regen_table must be 'shipped' or 'mirrored', got {regen_table!r}"
        raise ValueError(msg)
    veh = fastsim.Vehicle.from_dict(d)
    veh.set_save_interval(1 if history else None)  # histories: the missed steps, the SOC
    return veh


def _mirror_efficiency_table(interp: dict) -> None:
    """Extend the motor's efficiency table to negative output power, mirrored.

    FASTSim 3.1 looks a one-sided table (grid from 0) up at max(P/P_max, 0), so every
    regenerating step gets the zero-power efficiency (0.84 for the Zoe) whatever its power;
    our full model reads the same table at |P|. The mirrored table makes FASTSim do the same.
    """
    grid = interp["data"]["grid"][0]["data"]
    values = interp["data"]["values"]["data"]
    if grid[0] != 0.0:
        msg = f"expected an efficiency table from zero power, got a grid from {grid[0]}"
        raise ValueError(msg)
    new_grid = [-x for x in grid[:0:-1]] + list(grid)
    new_values = list(values[:0:-1]) + list(values)
    interp["data"]["grid"][0].update(data=new_grid, dim=[len(new_grid)])
    interp["data"]["values"].update(data=new_values, dim=[len(new_values)])


@functools.cache
def _sim_params():
    import fastsim

    sp = fastsim.SimParams.default().to_dict()
    sp["trace_miss_opts"] = "Allow"  # drive on after a miss; the run is flagged below
    return fastsim.SimParams.from_dict(sp)


def max_soc() -> float:
    """The Zoe's maximum SOC in FASTSim (where ``SimDrive.run`` starts)."""
    return float(_vehicle_dict()["pt_type"]["BEV"]["res"]["max_soc"])


def simulate(
    trace: Trace,
    *,
    soc_start: float | None = SOC_START,
    regen_table: str = "shipped",
    history: bool = True,
) -> dict:
    """FASTSim's full result (``SimDrive.to_dict()``, with histories) for a trace.

    ``soc_start=None`` runs FASTSim's own way (``run``: from the maximum SOC).
    ``regen_table="mirrored"``: the motor's efficiency table mirrored to regeneration
    (:func:`_mirror_efficiency_table`), for comparison. ``history=False``: final states
    only (about twice as fast). Raises FASTSim's ``RuntimeError`` if it refuses the trace.
    """
    import fastsim

    cyc = fastsim.Cycle.from_dict(
        {
            "time_seconds": trace.t_s.tolist(),
            "speed_meters_per_second": trace.v_mps.tolist(),
            "grade": trace.grade.tolist(),
            "init_elev_meters": 0.0,
        }
    )
    sd = fastsim.SimDrive(_vehicle(soc_start, regen_table, history), cyc, _sim_params())
    if soc_start is None:
        sd.run()
    else:
        sd.run_once()
    return sd.to_dict()


def drive(
    trace: Trace,
    *,
    soc_start: float | None = SOC_START,
    regen_table: str = "shipped",
    history: bool = True,
) -> Run:
    """Drive a trace on FASTSim's Zoe from ``soc_start``; see the module docstring.

    ``history=False`` leaves ``first_miss_s`` and ``soc_max`` NaN (FASTSim's trace-miss
    flag is sticky, so its final state says whether every step was met).
    """
    try:
        d = simulate(trace, soc_start=soc_start, regen_table=regen_table, history=history)
    except RuntimeError as exc:  # FASTSim's own refusal (e.g. a charge beyond its limit)
        return _failed(trace, _message(exc))
    state = d["veh"]["state"]
    res = d["veh"]["pt_type"]["BEV"]["res"]
    first_miss_s = soc_max = float("nan")
    soc: tuple[float, ...] = ()
    if history:
        soc = tuple(float(x) for x in res["history"]["soc"])
        met = np.asarray(d["veh"]["history"]["cyc_met_overall"], dtype=bool)
        missed = np.flatnonzero(~met)
        first_miss_s = float(trace.t_s[missed[0]]) if missed.size else float("nan")
        soc_max = float(np.max(res["history"]["soc"]))
    return Run(
        energy_j=float(res["state"]["energy_out_electrical_joules"]),
        followed=bool(state["cyc_met_overall"]),
        ascent_j=float(state["energy_ascent_joules"]),
        mass_kg=float(state["mass_kilograms"]),
        distance_m=float(state["dist_meters"]),
        trace_distance_m=float(np.sum(trace.step_m)),
        first_miss_s=first_miss_s,
        soc_max=soc_max,
        soc=soc,
    )


def _message(exc: Exception) -> str:
    """FASTSim's innermost error message, without the Rust backtrace."""
    text = str(exc).split("Stack backtrace:")[0]
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return lines[-1].rstrip("]")[:200] if lines else type(exc).__name__


def _failed(trace: Trace, error: str) -> Run:
    nan = float("nan")
    return Run(nan, False, nan, nan, nan, float(np.sum(trace.step_m)), nan, nan, error=error)


def _serve() -> None:
    """The worker process: read pickled (trace, options) on stdin, write each Run to stdout.

    Only the pickles go to the real stdout; anything FASTSim prints goes to stderr.
    """
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    inp = sys.stdin.buffer
    while True:
        try:
            trace, kwargs = pickle.load(inp)
        except EOFError:
            return
        pickle.dump(drive(trace, **kwargs), out)
        out.flush()


class Worker:
    """:func:`drive` in a separate process, so that a FASTSim crash costs one run.

    A run whose process dies (or takes longer than ``timeout_s``) comes back as
    ``followed=False`` with ``error`` saying so, and the next run starts a new process.
    (A plain subprocess rather than :mod:`multiprocessing`, whose spawned children
    re-import the caller's main module.) Use as a context manager: the process is stopped
    on exit.
    """

    CRASH = "FASTSim crashed (its process died)"

    def __init__(self, timeout_s: float = 300.0) -> None:
        self.timeout_s = timeout_s
        self.crashes = 0
        self._proc: subprocess.Popen | None = None

    def _start(self) -> None:
        root = str(Path(__file__).resolve().parents[1])
        path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)
        code = "from benchmarks.fastsim_drive import _serve; _serve()"
        self._proc = subprocess.Popen(
            [sys.executable, "-c", code],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env={**os.environ, "PYTHONPATH": path},
        )

    def drive(self, trace: Trace, **kwargs) -> Run:
        if self._proc is None or self._proc.poll() is not None:
            self._start()
        proc = self._proc
        try:
            pickle.dump((trace, kwargs), proc.stdin)
            proc.stdin.flush()
            # selectors (epoll/poll), not select.select: a process holding more than 1024
            # files (a test session with many regions mapped) gets higher fd numbers.
            with selectors.DefaultSelector() as sel:
                sel.register(proc.stdout, selectors.EVENT_READ)
                ready = sel.select(self.timeout_s)
            if ready:
                return pickle.load(proc.stdout)
        except (EOFError, BrokenPipeError, pickle.UnpicklingError):
            pass  # the process died: a crash
        self.crashes += 1
        self._stop(kill=True)
        return _failed(trace, self.CRASH)

    def _stop(self, *, kill: bool = False) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if kill:
            proc.kill()
        else:
            proc.stdin.close()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        for stream in (proc.stdin, proc.stdout):
            stream.close()

    def __enter__(self) -> Worker:
        return self

    def __exit__(self, *exc) -> None:
        self._stop()


def pitfall_checks() -> dict[str, dict]:
    """Each pitfall, on a small trace built for it: what goes wrong, and that it is handled.

    Returns ``{name: {"ok": bool, ...figures}}``:

    - ``grade``: a 1.9 km drive at up to 50 km/h over 37 m grade pieces (+8, −2, +5, 0 %):
      the climb FASTSim would charge with the grade sampled at the 1 s instants, and the
      climb it does charge with the grade by distance, against the road's height change;
    - ``soc``: a 2 km descent at 50 km/h on −5 %: FASTSim's own ``run`` (from the maximum
      SOC) against ``run_once`` from :data:`SOC_START` (regeneration credited);
    - ``regen_table``: the same descent on −8 %: our full model against FASTSim with its
      table as shipped and mirrored (within 1 % of ours);
    - ``hard_brake``: 90 km/h to rest at 4 m/s² on level road: FASTSim refuses the run;
    - ``trace_miss``: 90 km/h up a 25 % climb (beyond the Zoe's 92 kW at the wheels) then
      2 %: after the first miss FASTSim's grade is the first step's, not the road's, and
      :func:`drive` flags the run.
    """
    out: dict[str, dict] = {}
    # 1. grade by distance
    t = np.arange(0.0, 160.05, 0.1)
    v = np.minimum(np.minimum(t * 1.5, 50 / 3.6), (t[-1] - t) * 1.5)
    prof = SpeedProfile.from_speed_trace(t, v)
    x = prof.x_m
    grade = np.array([0.08, -0.02, 0.05, 0.0])[(x // PIECE_M).astype(int) % 4]
    h = np.concatenate(([0.0], np.cumsum(np.diff(x) * grade[:-1])))  # piecewise-linear road
    prof = SpeedProfile(t_s=t, x_m=x, v_mps=v, a_mps2=prof.a_mps2, grade=grade, elevation_m=h)
    want = float(h[-1] - h[0])
    by_dist, at_inst = resample(prof), resample(prof, grade_by="instant")
    run = drive(by_dist)
    fs_climb = run.ascent_j / (run.mass_kg * FASTSIM_G_MPS2)
    out["grade"] = {
        "profile_climb_m": want,
        "instant_climb_m": at_inst.climb_m,
        "distance_climb_m": by_dist.climb_m,
        "fastsim_climb_m": fs_climb,
        "ok": bool(abs(fs_climb - want) < 0.01 and abs(at_inst.climb_m - want) > 0.1),
    }
    # 2. initial SOC
    t = np.arange(0.0, 160.0, 1.0)
    v = np.minimum(np.minimum(t, 50 / 3.6), (t[-1] - t))
    trace = resample(SpeedProfile.from_speed_trace(t, v, grade=-0.05))
    own = drive(trace, soc_start=None)
    ours = drive(trace)
    out["soc"] = {
        "max_soc": max_soc(),
        "run_from_max_soc_kwh": own.energy_j / 3.6e6,
        "run_from_max_soc_error": own.error,
        "run_once_kwh": ours.energy_j / 3.6e6,
        "soc_start": SOC_START,
        "ok": bool(ours.energy_j < 0 and (own.error or own.energy_j > ours.energy_j + 3.6e4)),
    }
    # the regeneration efficiency: the same descent on −8 %, ours against FASTSim's two tables
    steep = resample(SpeedProfile.from_speed_trace(t, v, grade=-0.08))
    height = np.concatenate(([0.0], np.cumsum(steep.grade[1:] * steep.step_m)))
    p = SpeedProfile.from_speed_trace(steep.t_s, steep.v_mps, grade=steep.grade)
    p = SpeedProfile(p.t_s, p.x_m, p.v_mps, p.a_mps2, p.grade, elevation_m=height)
    ours_j = evaluate(p, load_vehicle("zoe-2022")).terminal_j
    shipped, mirrored = drive(steep), drive(steep, regen_table="mirrored")
    out["regen_table"] = {
        "ours_kwh": ours_j / 3.6e6,
        "shipped_kwh": shipped.energy_j / 3.6e6,
        "mirrored_kwh": mirrored.energy_j / 3.6e6,
        "ok": bool(abs(mirrored.energy_j - ours_j) < 0.01 * abs(ours_j)),
    }
    # hard braking: 90 km/h to rest at 4 m/s² on level road, ~125 kW at the wheels
    t = np.arange(0.0, 200.0, 1.0)
    v = np.minimum(np.minimum(t * 2.0, 25.0), np.maximum((150.0 - t) * 4.0, 0.0))
    brake = drive(resample(SpeedProfile.from_speed_trace(t, v)))
    out["hard_brake"] = {
        "error": brake.error,
        "ok": bool("exceeds current max charge power" in brake.error and not brake.followed),
    }
    # 3. trace miss
    t = np.arange(0.0, 301.0, 1.0)
    v = np.minimum(t * 2.0, 90 / 3.6)
    g = np.where(t <= 100, 0.0, np.where(t <= 200, 0.25, 0.02))
    g[0] = 0.01  # the first step's grade, which FASTSim keeps after a miss
    trace = Trace(t, v, g, 0.5 * (v[1:] + v[:-1]), np.zeros_like(t))
    d = simulate(trace)
    hist = d["veh"]["history"]
    met = np.asarray(hist["cyc_met_overall"], dtype=bool)
    grade_curr = np.asarray(hist["grade_curr"])
    i_miss = int(np.flatnonzero(~met)[0]) if (~met).any() else -1
    after = grade_curr[i_miss + 1 :] if i_miss >= 0 else np.zeros(0)
    run = drive(trace)
    out["trace_miss"] = {
        "first_miss_s": float(t[i_miss]) if i_miss >= 0 else float("nan"),
        "grade_after_miss": sorted(set(np.round(after, 4).tolist())),
        "road_grade_after_miss": sorted(set(np.round(g[i_miss:], 4).tolist())),
        "flagged": not run.followed,
        "ok": bool(i_miss >= 0 and np.allclose(after, g[0]) and not run.followed),
    }
    return out

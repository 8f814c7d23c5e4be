"""Stop-to-stop sections: a path's end-to-end synthesis, evaluated and cached in parts.

A synthesized route comes to rest at every stop it makes (docs/model.md §1: each
stop-to-stop stretch is one Hill-model run from rest to rest), and the plan of
one stretch never looks past a stop (:func:`app.synthesis.route_profile.plan_plateaus`
treats a stop as speed 0 on both sides). So the end-to-end profile of a path
is exactly the concatenation of its *sections* (the edges from one stop, or
the origin, to the next stop, or the destination, with the dwell at that
stop), each synthesized on its own, and the predictive energy and the time
are sums over sections. Candidate paths between one origin and destination
share most of their sections, so each distinct section is
synthesized once per query (:class:`SectionCache`); the sample grid restarts
at every section (``restart_grid_at_stops``), so a section's samples, and its
energy, do not depend on the path it was first met on (to rounding).

A section is named by its edges, the start offset on its first edge (the
origin's, or 0), the end offset on its last (the destination's, or None for
its end) and the dwell at its final stop: that is everything its synthesis
depends on. Whether the signals are red does not enter the key: it decides
*where* the sections of a path end, and a section that contains a signal
(not stopped at, in the green case) is a different edge sequence from any
section of the red case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.energy import Steps, Vehicle, predictive_power_w
from app.energy.evaluate import RunningTotals, stretch_totals
from app.graph.region import RegionGraph
from app.profile import SpeedProfile
from app.routing.path_plan import edge_end_stops, plan_runs, stop_counts_of_paths
from app.synthesis import DriverModel, refill_grid, synthesize_runs
from app.synthesis.capping import TractionLimits

SectionKey = tuple[tuple[int, ...], float, float | None, float]


class SectionBatch:
    """Sections synthesized together: their one profile, and its full-model running
    totals (:class:`~app.energy.evaluate.RunningTotals`) over the steps of the sections
    asked for (:meth:`totals_for`): only the returned routes' sections need them."""

    def __init__(self, profile: SpeedProfile, vehicle: Vehicle, dt_s: float, steps: Steps) -> None:
        self.profile = profile  # steady pieces sampled at their ends only
        self.dt_s = dt_s
        self._vehicle = vehicle
        self._steps = steps  # the profile's, from the predictive pass
        self._totals: RunningTotals | None = None
        self._covered = np.zeros(steps.dt_s.size, dtype=bool)

    def totals_for(self, sections: list[Section]) -> RunningTotals:
        """The running totals, right over (at least) the steps of ``sections`` (all of
        this batch): computed again over the union when a section is not covered yet."""
        want = np.zeros(self._covered.size + 1, dtype=np.int64)
        for s in sections:
            want[s.i0] += 1
            want[s.i1] -= 1
        need = np.cumsum(want[:-1]) > 0
        if self._totals is None or np.any(need & ~self._covered):
            self._covered |= need
            self._totals = RunningTotals.of(self.profile, self._vehicle, self._steps,
                                            used=np.flatnonzero(self._covered))  # fmt: skip
        return self._totals


@dataclass(frozen=True)
class Section:
    """One stop-to-stop section's synthesis: samples ``i0 … i1`` of a batch profile.

    ``energy_j`` is the predictive traction plus accessory energy (the ranking
    metric), ``duration_s`` the time from leaving the first stop to leaving the
    last (the dwell at the final stop included). ``limited_s`` is the time driven at
    the vehicle's limit; ``stall`` the ``(offset_m, grade)`` where the section holds a
    grade the vehicle cannot drive (it is then the driver's wish), else None.
    """

    energy_j: float
    duration_s: float
    batch: SectionBatch
    i0: int
    i1: int
    limited_s: float = 0.0
    stall: tuple[float, float] | None = None


class SectionCache(dict[SectionKey, Section]):
    """The sections synthesized so far for one (vehicle, driver, dt) case: one query's."""


@dataclass(frozen=True)
class PathSpec:
    """A path to evaluate: edge indices and where on the first and last edge it runs (m)."""

    edges: list[int]
    start_offset_m: float
    end_offset_m: float


def evaluate_sections(
    region: RegionGraph,
    paths: list[PathSpec],
    driver: DriverModel,
    vehicle: Vehicle,
    *,
    red: bool,
    dt_s: float,
    cache: SectionCache,
    traction: TractionLimits | None = None,
) -> list[tuple[list[Section], float]]:
    """Each path's sections in driving order, synthesizing those not in ``cache``.

    All sections missing from the cache, over all the paths, are planned in one
    vectorized call over their edges and synthesized in one call (one sampling, one
    energy pass: the per-call overhead is most of a short section's cost), each on its
    own restarting sample grid, capped by the vehicle's ``traction`` limits if given
    (the cache must belong to one such case). Also returns, per path, its total dwell
    in s (:func:`path_summaries` gives its length and stops).
    """
    layouts = _layouts(region, paths, red=red)
    # Sections missing from the cache, each once (dict: ordered, no repeats).
    todo = dict.fromkeys(k for keys, _ in layouts for k in keys if k not in cache)
    if todo:
        _synthesize(region, list(todo), driver, vehicle, dt_s, cache, traction)
    return [([cache[k] for k in keys], dwell_s) for keys, dwell_s in layouts]


def _concat(paths: list[PathSpec]) -> tuple[list[int], np.ndarray, np.ndarray]:
    """The paths' edges one after another (as a list and an array), and the index of each
    path's last edge."""
    flat = [x for p in paths for x in p.edges]
    last = np.cumsum([len(p.edges) for p in paths]) - 1
    return flat, np.asarray(flat, dtype=np.int64), last


def _layouts(
    region: RegionGraph, paths: list[PathSpec], *, red: bool
) -> list[tuple[list[SectionKey], float]]:
    """Each path's section keys, in driving order, and its total dwell (s): the stops of
    all paths found in one vectorized pass (the per-path numpy calls were a tenth of a
    query), the keys cut from them."""
    flat, e, last = _concat(paths)
    stop, dwell = edge_end_stops(region, e, red=red, last=last)
    ends = np.union1d(np.flatnonzero(stop), last)  # every section's last edge
    lows = np.concatenate(([0], ends[:-1] + 1))
    path_of = np.searchsorted(last, ends)
    first = np.concatenate(([0], last[:-1] + 1))
    at_end = ends == last[path_of]
    is_first, is_last = (lows == first[path_of]).tolist(), at_end.tolist()
    dwell_end = np.where(at_end, 0.0, dwell[ends]).tolist()  # none at the path's end
    keys: list[list[SectionKey]] = [[] for _ in paths]
    for m, (lo, hi, pi) in enumerate(zip(lows.tolist(), ends.tolist(), path_of.tolist(),
                                         strict=True)):  # fmt: skip
        p = paths[pi]
        keys[pi].append((tuple(flat[lo:hi + 1]), p.start_offset_m if is_first[m] else 0.0,
                         p.end_offset_m if is_last[m] else None, dwell_end[m]))  # fmt: skip
    total = np.bincount(path_of, weights=dwell_end, minlength=len(paths)).tolist()
    return list(zip(keys, total, strict=True))


def path_summaries(region: RegionGraph, paths: list[PathSpec]) -> list[dict]:
    """Each path's ``length_m`` (as path_plan measures it: each edge from its start, the
    origin's offset on the first, to its end, the destination's offset on the last) and
    ``stops`` (counts of each stop type at intermediate edge ends, as PathPlan), all paths
    in one pass."""
    _, e, last = _concat(paths)
    length = np.asarray(region.edge_length_m[e], dtype=np.float64)
    first = np.concatenate(([0], last[:-1] + 1))
    start = np.minimum(np.maximum([p.start_offset_m for p in paths], 0.0), length[first])
    end = np.minimum(np.maximum([p.end_offset_m for p in paths], 0.0), length[last])
    total = np.add.reduceat(length, first) - length[last] - start + end
    # One edge: from the origin's offset to the destination's (never negative).
    one = first == last
    total[one] = np.maximum(end[one] - start[one], 0.0)
    stops = stop_counts_of_paths(region, e, last)
    return [{"length_m": float(t), "stops": c} for t, c in zip(total.tolist(), stops, strict=True)]


def _synthesize(
    region: RegionGraph,
    keys: list[SectionKey],
    driver: DriverModel,
    vehicle: Vehicle,
    dt_s: float,
    cache: SectionCache,
    traction: TractionLimits | None = None,
) -> None:
    """Synthesize the sections ``keys`` end to end in one call; put each in ``cache``.

    A key holds all a section needs (its edges, the offsets on its first and last
    edge, the dwell at its end), so the batch is planned in one vectorized call over
    all their edges, every section ending in a stop (the path's last one too: the
    batch goes on after it, and a stop without dwell is the same rest-to-rest run).
    """
    sizes = np.array([len(k[0]) for k in keys])
    e = np.fromiter((x for k in keys for x in k[0]), dtype=np.int64, count=int(sizes.sum()))
    last = np.cumsum(sizes) - 1
    first = last - sizes + 1
    length = np.asarray(region.edge_length_m[e], dtype=np.float64)
    start = np.zeros(e.size)
    end = length.copy()
    start[first] = np.minimum(np.maximum([k[1] for k in keys], 0.0), length[first])
    cut = [i for i, k in enumerate(keys) if k[2] is not None]
    end[last[cut]] = np.minimum(np.maximum([keys[i][2] for i in cut], 0.0), length[last[cut]])
    stop = np.zeros(e.size, dtype=bool)
    stop[last] = True
    dwell = np.zeros(e.size)
    dwell[last] = [k[3] for k in keys]
    runs = plan_runs(region, e, start, end, stop, dwell)
    prof = synthesize_runs(
        runs.lengths_m,
        runs.limits_mps,
        runs.stops,
        runs.dwells_s,
        driver,
        dt_s=dt_s,
        grade_breaks_m=runs.breaks_m,
        grade_values=runs.grade_values,
        sample_grade_breaks=True,
        restart_grid_at_stops=True,
        thin_steady_pieces=True,
        traction=traction,
    )
    # Section starts: restarts come only from the sections' final stops, in order; a
    # section of no duration shares its start with the next one (and gets no samples).
    starts = np.asarray(prof.meta["section_start_s"], dtype=np.float64)
    if starts.size != len(keys):  # not expected: every section's stop is a restart
        msg = f"batch of {len(keys)} sections reported {starts.size} starts"
        raise RuntimeError(msg)
    ends_s = np.append(starts[1:], float(prof.t_s[-1]))
    idx = np.searchsorted(prof.t_s, starts - 1e-9)  # a restart within 1e-9 s is merged
    idx_end = np.append(idx[1:], prof.t_s.size - 1)
    steps = Steps.from_profile(prof)
    cum_j = cumulative_energy_j(prof, vehicle, steps)
    dur = ends_s - starts
    energy = cum_j[idx_end] - cum_j[idx] + vehicle.accessory_w * dur
    batch = SectionBatch(prof, vehicle, dt_s, steps)
    limited, stalls = _limits_by_section(prof, starts, idx, idx_end)
    for m, key in enumerate(keys):
        cache[key] = Section(float(energy[m]), float(dur[m]), batch, int(idx[m]), int(idx_end[m]),
                             float(limited[m]), stalls.get(m))  # fmt: skip


def _limits_by_section(prof: SpeedProfile, starts, idx, idx_end):
    """Per section of a batch: the time at the vehicle's limit (s), and where it stalls
    (offset in the section, m, and grade), from the batch profile's capping meta."""
    n = starts.size
    iv = prof.meta.get("limited_intervals_s")
    limited = np.zeros(n)
    if iv is not None and len(iv):
        # Capped pieces never span a stop (the vehicle is back on its wish before it).
        mid = 0.5 * (iv[:, 0] + iv[:, 1])
        sec = np.clip(np.searchsorted(starts, mid, side="right") - 1, 0, n - 1)
        limited = np.bincount(sec, weights=iv[:, 1] - iv[:, 0], minlength=n)
    stalls: dict[int, tuple[float, float]] = {}
    x_start = prof.x_m[idx]
    for x_m, grade in prof.meta.get("stalls", ()):
        m = int(np.clip(np.searchsorted(prof.x_m[idx_end], x_m - 1e-9), 0, n - 1))
        stalls.setdefault(m, (float(x_m - x_start[m]), float(grade)))
    return limited, stalls


def section_totals(sections: list[Section]) -> tuple[float, float, bool, str]:
    """Full-model terminal energy (J, accessory included), net tractive energy (J),
    feasibility and its message of the path made of ``sections``: what
    :func:`~app.energy.evaluate` gives for their joined profile, summed per section."""
    totals = prepare_totals(sections)
    return stretch_totals([(totals[id(s.batch)], s.i0, s.i1) for s in sections])


def section_steps(sections: list[Section]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path made of ``sections``, step by step: the full model's terminal power (W,
    accessory included), the step lengths (s) and the distance at each step's end (m from
    the path's start): what the state of charge is integrated over."""
    totals = prepare_totals(sections)
    power, dt, dx = [], [], []
    for s in sections:
        r = totals[id(s.batch)]
        power.append(r.trace.terminal_w[s.i0 : s.i1])
        dt.append(r.steps.dt_s[s.i0 : s.i1])
        dx.append(np.diff(s.batch.profile.x_m[s.i0 : s.i1 + 1]))
    if not power:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    return np.concatenate(power), np.concatenate(dt), np.cumsum(np.concatenate(dx))


def prepare_totals(sections: list[Section]) -> dict[int, RunningTotals]:
    """Each batch's running totals over (at least) the steps of ``sections`` that are
    its own, by ``id`` of the batch; asked once for all the routes to be returned, each
    batch computes them once."""
    by_batch: dict[int, tuple[SectionBatch, list[Section]]] = {}
    for s in sections:
        by_batch.setdefault(id(s.batch), (s.batch, []))[1].append(s)
    return {key: batch.totals_for(secs) for key, (batch, secs) in by_batch.items()}


def cumulative_energy_j(
    prof: SpeedProfile, vehicle: Vehicle, steps: Steps | None = None
) -> np.ndarray:
    """Predictive traction energy from the first sample to each sample, J (accessory apart).
    ``steps``: the profile's :meth:`~app.energy.Steps.from_profile`, if the caller has it."""
    steps = Steps.from_profile(prof) if steps is None else steps
    step_j = predictive_power_w(steps.v_mps, steps.a_mps2, steps.grade, vehicle) * steps.dt_s
    return np.concatenate(([0.0], np.cumsum(step_j)))


def join_sections(sections: list[Section], meta: dict | None = None) -> SpeedProfile:
    """The end-to-end profile of a path from its sections (each shifted to where it starts),
    on each section's full sample grid (:func:`~app.synthesis.refill_grid` puts back the
    cruise and dwell samples the batch synthesis leaves out).

    Batch profiles come from :func:`~app.synthesis.synthesize_runs`, which always
    gives ``elevation_m``.
    """
    parts = []
    t_at = x_at = h_at = 0.0
    for n, s in enumerate(sections):
        b = s.batch.profile
        sl = slice(s.i0, s.i1 + 1)
        t0, x0, h0 = b.t_s[s.i0], b.x_m[s.i0], b.elevation_m[s.i0]
        t, x, v, a, g, h = refill_grid(b.t_s[sl], b.x_m[sl], b.v_mps[sl], b.a_mps2[sl],
                                       b.grade[sl], b.elevation_m[sl], s.batch.dt_s)  # fmt: skip
        stop = None if n == len(sections) - 1 else -1  # a section's end is the next's start
        parts.append((t[:stop] - t0 + t_at, x[:stop] - x0 + x_at, v[:stop], a[:stop],
                      g[:stop], h[:stop] - h0 + h_at))  # fmt: skip
        t_at += s.duration_s
        x_at += float(b.x_m[s.i1] - x0)
        h_at += float(b.elevation_m[s.i1] - h0)
    t, x, v, a, g, h = (np.concatenate(c) for c in zip(*parts, strict=True))
    return SpeedProfile(t_s=t, x_m=x, v_mps=v, a_mps2=a, grade=g, meta=dict(meta or {}),
                        elevation_m=h)  # fmt: skip

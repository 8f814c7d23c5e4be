"""A path re-synthesized end to end and priced by every energy model.

:class:`RouteEvaluator` is the part of :class:`~app.routing.router.RegionRouter` that
turns a path (edges and end offsets) into an :class:`EvaluatedRoute`: its sections
synthesized (:mod:`app.routing.sections`), the predictive energy that ranks it, the full
model and the tractive energy of the routes returned, its battery (:func:`add_battery`)
and its additive cost for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from app.energy import Vehicle
from app.energy.battery import soc_along
from app.energy.traction import traction_limits
from app.graph.region import RegionGraph
from app.profile import SpeedProfile
from app.routing.options import RouteOptions
from app.routing.sections import (
    PathSpec,
    Section,
    SectionCache,
    cumulative_energy_j,
    evaluate_sections,
    join_sections,
    path_summaries,
    section_steps,
    section_totals,
)
from app.routing.weights import Weights

if TYPE_CHECKING:
    from app.routing.router import WeightBundle


@dataclass(frozen=True)
class RouteBattery:
    """The battery along a route, from :attr:`RouteOptions.soc_start_pct`.

    With two signal cases (``signals="expected"``) the arrival SoC and the lost
    regeneration are their weighted means; the lowest SoC is the lower case's and the
    route is ``reachable`` only if both stay at or above the reserve.
    ``below_reserve_m``: where the SoC first falls below the reserve (m from the origin,
    the first case that does), else None.
    """

    soc_start_pct: float
    soc_reserve_pct: float
    soc_arrival_pct: float
    soc_min_pct: float
    reachable: bool
    regen_lost_j: float
    below_reserve_m: float | None = None

    def message(self) -> str:
        """Why the route is not reachable (empty if it is)."""
        if self.reachable:
            return ""
        at = "" if self.below_reserve_m is None else f" {self.below_reserve_m / 1000:.1f} km in"
        return (f"not reachable from {self.soc_start_pct:g} % SoC: the battery falls below "
                f"the {self.soc_reserve_pct:g} % reserve{at} (lowest {self.soc_min_pct:.1f} %, "
                f"arrival {self.soc_arrival_pct:.1f} %)")  # fmt: skip


@dataclass
class EvaluatedRoute:
    """One path, re-synthesized end to end and evaluated (energies in J, time in s)."""

    edges: list[int]
    start_offset_m: float
    end_offset_m: float
    energy_j: float  # predictive traction + accessory: the ranking metric
    energy_full_j: float  # full powertrain at the terminals, accessory included
    tractive_j: float  # net at the wheels
    ttt_s: float  # total travel time, dwell included
    distance_m: float
    stops: dict[str, int]
    additive_energy_j: float | None = None
    additive_time_s: float | None = None
    feasible: bool = True
    message: str = ""
    limited_s: float = 0.0  # time driven at the vehicle's limit (expected over signal cases)
    flags: dict[str, bool] = field(default_factory=dict)
    battery: RouteBattery | None = None
    charge_stops: list | None = None  # a charging plan's stops (app/routing/charging.py)
    soc_resets: list[tuple[float, float]] = field(default_factory=list)
    """Where a charging plan's SoC is set anew: (distance from the origin m, SoC %)."""
    case_sections: list[tuple[float, list[Section], dict]] = field(default_factory=list, repr=False)
    _cases: list[tuple[float, SpeedProfile]] | None = field(default=None, repr=False)

    @property
    def cases(self) -> list[tuple[float, SpeedProfile]]:
        """Each signal case's weight and end-to-end profile (joined from its sections)."""
        if self._cases is None:
            self._cases = [(w, join_sections(secs, meta)) for w, secs, meta in self.case_sections]
        return self._cases

    @property
    def profile(self) -> SpeedProfile | None:
        """The synthesized profile of the more likely signal case (the only one, mostly)."""
        return max(self.cases, key=lambda wp: wp[0])[1] if self.cases else None


class RouteEvaluator:
    """Evaluation of paths on one region (``region``, ``turn_ids``, ``graph`` and
    ``_conditional_end``: set by the router)."""

    region: RegionGraph

    # ---------------------------------------------------------------- evaluation
    def evaluate_path(
        self,
        edges: list[int],
        vehicle: Vehicle,
        options: RouteOptions,
        *,
        start_offset_m: float = 0.0,
        end_offset_m: float | None = None,
        full: bool = True,
        sections: SectionCache | None = None,
    ) -> EvaluatedRoute:
        """Re-synthesize ``edges`` end to end and evaluate every energy model.

        The synthesis runs section by section (:mod:`app.routing.sections`: the
        profile is the same, but a stop-to-stop section already synthesized for another
        candidate in ``sections`` is not synthesized again); the cache must belong to
        this vehicle and these options.

        With ``signals="expected"`` the figures are the ``p_red``-weighted mean of
        the all-red and all-green profiles (each signal's effect is, to the
        additive model's accuracy, independent of the others); ``profile`` is the
        more likely of the two. ``full=False`` computes the predictive energy
        only (the ranking metric; full-model and tractive figures stay NaN until
        :meth:`complete` adds them from the synthesized sections).
        """
        length = float(self.region.edge_length_m[edges[-1]])
        end = length if end_offset_m is None else end_offset_m
        spec = PathSpec(list(edges), start_offset_m, end)
        (ev,) = self.evaluate_paths([spec], vehicle, options, sections=sections)
        return add_battery(self.complete(ev), vehicle, options) if full else ev

    def evaluate_paths(
        self,
        paths: list[PathSpec],
        vehicle: Vehicle,
        options: RouteOptions,
        *,
        sections: SectionCache | None = None,
    ) -> list[EvaluatedRoute]:
        """:meth:`evaluate_path` with ``full=False`` for many paths, synthesized together.

        Every section the paths need and ``sections`` lacks is synthesized in one batch
        per signal case (:func:`~app.routing.sections.evaluate_sections`).
        """
        r = self.region
        driver = options.driver
        cache = SectionCache() if sections is None else sections
        traction = _traction(vehicle, options)
        cases_of = [self._signal_cases(p.edges, options) for p in paths]
        # All paths' sections of one signal case in one batch.
        results: dict[tuple[int, bool], tuple[list[Section], float]] = {}
        for red in (True, False):
            idx = [i for i, cases in enumerate(cases_of) if any(c == red for _, c in cases)]
            if idx:
                out = evaluate_sections(r, [paths[i] for i in idx], driver, vehicle, red=red,
                                        dt_s=options.dt_s, cache=cache,
                                        traction=traction)  # fmt: skip
                results.update({(i, red): o for i, o in zip(idx, out, strict=True)})
        evaluated = []
        summaries = path_summaries(r, paths) if paths else []
        for i, p in enumerate(paths):
            cases = cases_of[i]
            case_sections = []
            energy_j = ttt_s = limited_s = 0.0
            summary = summaries[i]
            stall = None
            for weight, red in cases:
                secs, dwell_s = results[(i, red)]
                meta = {"stops": len(secs), "dwell_s": dwell_s,
                        "route_length_m": summary["length_m"],
                        "max_accel_mps2": driver.max_accel_mps2}  # fmt: skip
                case_sections.append((weight, secs, meta))
                energy_j += weight * sum(s.energy_j for s in secs)
                ttt_s += weight * sum(s.duration_s for s in secs)
                limited_s += weight * sum(s.limited_s for s in secs)
                if stall is None:
                    stall = _first_stall(secs)
            evaluated.append(EvaluatedRoute(
                edges=list(p.edges),
                start_offset_m=p.start_offset_m,
                end_offset_m=p.end_offset_m,
                energy_j=energy_j,
                energy_full_j=float("nan"),
                tractive_j=float("nan"),
                ttt_s=ttt_s,
                distance_m=summary["length_m"],
                stops=summary["stops"],
                case_sections=case_sections,
                feasible=stall is None,
                message="" if stall is None else _stall_message(*stall, vehicle),
                limited_s=limited_s,
            ))  # fmt: skip
        return evaluated

    def _signal_cases(self, edges: list[int], options: RouteOptions) -> list[tuple[float, bool]]:
        """(weight, red) of each signal case a path is driven in."""
        w, red, green = signal_cases(np.array([self._conditional_end[edges[:-1]].any()]),
                                     options)  # fmt: skip
        return [(float(w[0]), True)] * bool(red[0]) + [(1.0 - float(w[0]), False)] * bool(green[0])

    @staticmethod
    def complete(ev: EvaluatedRoute) -> EvaluatedRoute:
        """Add the full-powertrain and tractive figures (and feasibility) to ``ev``.

        Summed over its sections (:func:`~app.routing.sections.section_totals`), whose
        batches were synthesized for ``ev``'s vehicle: the figures of
        :func:`~app.energy.evaluate` of its joined profile, without joining it.
        """
        full = tractive = 0.0
        for weight, secs, _ in ev.case_sections:
            terminal_j, net_j, feasible, message = section_totals(secs)
            full += weight * terminal_j
            tractive += weight * net_j
            if not feasible and ev.feasible:  # a stall's message says more
                ev.feasible, ev.message = False, message
        ev.energy_full_j, ev.tractive_j = full, tractive
        return ev

    def endpoint_costs(
        self, w: Weights, edges, offsets_m, *, start: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Additive energy (J) and time (s) of a route's first (``start``) or last edges.

        Start: launch from rest, then the rest of the edge from the offset. End: brake
        to rest, minus the part of the edge beyond the offset (the arc into an edge
        charges all of it). So source + arcs + target is the additive cost of a route.
        """
        return w.endpoint(self.region, edges, offsets_m, start=start)

    def additive_cost(
        self,
        bundle: WeightBundle,
        edges: list[int],
        start_offset_m: float,
        end_offset_m: float,
        *,
        ends: tuple[tuple[float, float], tuple[float, float]] | None = None,
    ) -> tuple[float, float]:
        """The additive model's energy (J) and time (s) of a path, for comparison.

        ``ends``: the path's start and end weights ((J, s), (J, s)) at those offsets, if
        the caller has them (:meth:`route` computed them for its query's snapped edges).
        """
        w = bundle.weights
        try:
            turns = self.turn_ids[self.graph.arc_ids(edges)]
        except ValueError:  # a turn the router does not take (a U-turn away from a dead end)
            return float("nan"), float("nan")
        if ends is None:
            (s_e,), (s_t,) = self.endpoint_costs(w, edges[:1], [start_offset_m], start=True)
            (t_e,), (t_t,) = self.endpoint_costs(w, edges[-1:], [end_offset_m], start=False)
        else:
            (s_e, s_t), (t_e, t_t) = ends
        entered = np.asarray(edges[1:], dtype=np.int64)
        energy = s_e + t_e + w.turn_energy_j[turns].sum() + w.edge_energy_j[entered].sum()
        time = s_t + t_t + w.turn_time_s[turns].sum() + w.edge_time_s[entered].sum()
        return float(energy), float(time)


def signal_cases(conditional: np.ndarray, options: RouteOptions):
    """Per path (whether it meets a conditional stop: a signal, give-way or roundabout
    entry): the weight of its red case, and whether it is driven in the red case and in
    the green one (the green weight is the rest). With ``signals="expected"`` a path with
    a conditional stop is driven in both; one without, or with ``red``/``green``, in one."""
    both = conditional & (options.signals == "expected")
    red_only = ~both & ((options.signals == "red") | (~conditional & (options.signals != "green")))
    w_red = np.where(both, options.p_red, np.where(red_only, 1.0, 0.0))
    return w_red, both | red_only, ~red_only


def _traction(vehicle: Vehicle, options: RouteOptions):
    """The vehicle's traction limits, or None when the options ask for the wish alone."""
    return traction_limits(vehicle) if options.vehicle_limits else None


def _first_stall(sections: list[Section]) -> tuple[float, float] | None:
    """(offset along the path in m, grade) of the first stall among a path's sections."""
    offset = 0.0
    for s in sections:
        if s.stall is not None:
            return offset + s.stall[0], s.stall[1]
        b = s.batch.profile
        offset += float(b.x_m[s.i1] - b.x_m[s.i0])
    return None


def _stall_message(offset_m: float, grade: float, vehicle: Vehicle) -> str:
    return (
        f"the vehicle cannot drive this route: {vehicle.name} cannot climb the "
        f"{100 * grade:.0f} % grade {offset_m / 1000:.2f} km along it (beyond the force its "
        "motor can hold); the figures are those of the driver's wish there"
    )


def predictive_energy_j(profile: SpeedProfile, vehicle: Vehicle) -> float:
    """Predictive traction plus accessory energy of a profile, J: the ranking metric alone.

    The same sum the router prices its sections with
    (:func:`~app.routing.sections.cumulative_energy_j`), for a whole profile.
    """
    traction_j = float(cumulative_energy_j(profile, vehicle)[-1])
    return traction_j + vehicle.accessory_w * profile.duration_s


def rank_key(ev: EvaluatedRoute) -> tuple[bool, bool, float]:
    """Routes the vehicle can drive first, then those the battery reaches (where its
    figures are known), then by energy."""
    return (not ev.feasible, ev.battery is not None and not ev.battery.reachable, ev.energy_j)


def add_battery(ev: EvaluatedRoute, vehicle: Vehicle, options: RouteOptions) -> EvaluatedRoute:
    """Give ``ev`` (evaluated for ``vehicle`` and ``options``) its :class:`RouteBattery`
    from ``options.soc_start_pct`` (nothing without one), integrated over the full model's
    terminal power of its sections (:func:`~app.energy.battery.soc_along`); an
    unreachable route's ``message`` says so."""
    start = options.soc_start_pct
    if start is None:
        return ev
    reserve = options.soc_reserve_pct
    arrival = lost = 0.0
    lowest = float("inf")
    below_m = None
    for weight, secs, _ in ev.case_sections:
        power_w, dt_s, x_m = section_steps(secs)
        trace = soc_along(power_w, dt_s, vehicle, start)
        arrival += weight * trace.arrival_pct
        lost += weight * trace.regen_lost_j
        lowest = min(lowest, trace.min_pct)
        i = trace.first_below(reserve)
        if i is not None and below_m is None:
            below_m = float(x_m[i - 1]) if i > 0 else 0.0
    if lowest == float("inf"):
        lowest = arrival = start
    ev.battery = RouteBattery(start, reserve, arrival, lowest, below_m is None, lost, below_m)
    if not ev.battery.reachable:
        ev.message = "; ".join(m for m in (ev.message, ev.battery.message()) if m)
    return ev

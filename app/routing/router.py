"""The eco router of a region: candidates by additive weights, ranking by end-to-end synthesis.

Thesis Figure 2.1 and §2.8 (docs/model.md §5): origin and destination are snapped
onto edges; the additive energy and time weights (:mod:`app.routing.weights`)
choose a pool of candidate paths (the exact energy optimum, diverse
alternatives and near-duplicates, the exact time optimum, the shortest path);
every candidate is then re-synthesized
end to end (:func:`app.synthesis.synthesize_route` over its whole length,
grade included) and evaluated with the predictive terminal energy (the
ranking metric), the full powertrain and the tractive model. The synthesis of
a path is done stop-to-stop section by section (:mod:`app.routing.sections`),
which gives the same profile; the candidates of one query share most of their
sections, and each distinct one is synthesized once.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from app import deadline, parallel, timing
from app.energy import PredictivePower, Vehicle
from app.energy.vehicle import G_MPS2
from app.graph.build import STOP_GIVE_WAY, STOP_ROUNDABOUT, STOP_SIGNAL
from app.graph.region import RegionGraph
from app.memory import available_memory_bytes, bulk_allocations, trim_heap
from app.routing import hierarchy as hier
from app.routing.alternatives import deviations, pareto_mask, via_alternatives
from app.routing.evaluation import (
    EvaluatedRoute,
    RouteBattery,
    RouteEvaluator,
    _traction,
    add_battery,
    predictive_energy_j,
    rank_key,
)
from app.routing.flight import SingleFlight
from app.routing.lookup import OffsetError, RegionLookup
from app.routing.options import RouteOptions
from app.routing.search import (
    NoRouteError,
    Path,
    TurnGraph,
    Weighting,
    path_in_tree,
    reweight,
)
from app.routing.sections import (
    PathSpec,
    SectionCache,
    prepare_totals,
)
from app.routing.snap import Snap, same_point
from app.routing.weights import (
    ENDPOINT_PREFILL_EDGES,
    Weights,
    compute_weights,
)

J_PER_KWH = 3.6e6
WEIGHT_CACHE_SIZE = 32
"""Weight sets kept per region (one per vehicle × max_accel × signals × p_red)."""
MAX_ACCEL_STEP_MPS2 = 0.1
"""Resolution of ``max_accel`` in the weight sets' key, m/s² (docs/deploy.md: its effect)."""
P_RED_STEP = 0.05
"""Resolution of ``p_red`` in the weight sets' key."""
TREE_SEARCH_MAX_EDGES = 100_000
"""Up to this many road edges, k > 1 grows the full shortest-path trees for its via pool
and deviations (their candidates are better, docs/hierarchy.md); beyond, a tree costs a
second or more, and the pool comes from the hierarchy's via vertices alone."""
SET_BYTES_PER_ARC = 400
"""A weight set's memory per turn-graph arc, about: the weights, three weightings and two
customized hierarchies (docs/cost_model.md, docs/hierarchy.md, docs/scale.md measure it)."""
TRANSIENT_BYTES = 256 << 20
"""Working memory of a weight set's computation beyond what it keeps (its chunks)."""
MIB = 1 << 20
WEIGHT_CACHE_BYTES = 2 << 30
"""Memory the cached weight sets of one region may take together (at least two sets are
kept): 32 sets of a city, two or three of a 10^6-edge region."""
ROUTES_AT_ONCE = max(2, parallel.THREADS)
"""Routes a router searches and synthesizes at once; further requests wait their turn.
Under the GIL more threads than cores add no answers per second, while each route holds
its own working arrays (docs/scale.md measures what that costs at 10^6 edges)."""
CCH_ORDER_FILE = "cch_order.npy"
"""The hierarchy's vertex order, kept beside the region's cache arrays once computed."""
POOL_EXTRA = 2
"""Diverse candidates searched beyond the k requested, so that end-to-end re-synthesis
can promote a route the additive weights ranked a little lower."""
POOL_OVERLAP = 0.8
"""Largest shared fraction of length between two diverse candidates."""
NEAR_POOL = 2
"""Near-duplicates of the diverse routes added to the re-synthesized pool."""
DEVIATION_SLACK = 0.06
"""Only deviations within this fraction of the optimum's additive energy (or of 0.1 kWh,
whichever is larger) are re-synthesized: further off, the additive model is trusted.
(The pool has no sidetracks of :func:`~app.routing.alternatives.via_alternatives`:
docs/routing.md, "Candidates", says what they cost and found.)"""
DEVIATION_POOL = 6
"""One-arc deviations of the end-to-end best candidate re-synthesized in a second round
(within the same slack of its additive score), and as many local detours (6 rather than
4: docs/routing.md, "Candidates", has the measurement)."""
ENTRY_POOL = 6
"""Entries into that candidate (the forward tree's path to an arc into it, then its rest)."""
DEVIATION_BASES = 1
"""Candidates (best end-to-end first, each once) whose deviations a round re-synthesizes."""
DEVIATION_ROUNDS = 3
"""Most deviation rounds; a round runs only if the one before found a better route."""


@dataclass(frozen=True)
class CandidatePlan:
    """How wide :meth:`RegionRouter.route` searches for the ``k`` routes it returns.

    ``n_diverse`` via-vertex routes (the first is the additive optimum's through the
    trees) and ``n_near`` near-duplicates, the shortest path if ``shortest``, then up to
    ``deviation_rounds`` rounds of ``deviation_pool`` deviations and detours and
    ``entry_pool`` entries around the best route so far. The exact energy and time
    optima are always in the pool (the summary needs the fastest route).
    """

    n_diverse: int
    n_near: int
    shortest: bool
    deviation_pool: int
    entry_pool: int
    deviation_rounds: int


ONE_ROUTE_PLAN = CandidatePlan(
    n_diverse=0, n_near=0, shortest=True, deviation_pool=0, entry_pool=0, deviation_rounds=0
)
"""k = 1: only what finds the one eco route (docs/latency_breakdown.md: its measurement)."""


def candidate_plan(k: int) -> CandidatePlan:
    """The candidate plan for ``k`` routes: k = 1 searches only for the eco route (no
    alternatives to show), k > 1 the diverse pool of ``k`` + :data:`POOL_EXTRA`."""
    if k == 1:
        return ONE_ROUTE_PLAN
    return CandidatePlan(n_diverse=k + POOL_EXTRA, n_near=NEAR_POOL, shortest=True,
                         deviation_pool=DEVIATION_POOL, entry_pool=ENTRY_POOL,
                         deviation_rounds=DEVIATION_ROUNDS)  # fmt: skip


@dataclass(frozen=True)
class WeightBundle:
    """The weight sets of one (vehicle, driver, signals) case.

    ``energy`` (fitted cruise speeds: exact search, no negative cycles) and ``time``
    choose the eco and fastest candidates; ``length`` adds the shortest path to the
    pool that is re-synthesized (Yen's paths by length are the ones that most often
    beat the fitted energy weights' choice, benchmarks/bench_route.py).
    """

    weights: Weights
    energy: Weighting
    time: Weighting
    length: Weighting
    energy_h: hier.CustomizedHierarchy
    time_h: hier.CustomizedHierarchy
    length_h: hier.CustomizedHierarchy


class RouteNotFoundError(LookupError):
    """No path joins the snapped origin and destination."""


class InsufficientMemoryError(MemoryError):
    """A weight set does not fit in the memory this process may still take (a refusal
    the service answers with a 503 naming the region and what it needed)."""

    def __init__(self, region: str, needed_bytes: float, available_bytes: float) -> None:
        self.region = region
        self.needed_bytes = needed_bytes
        self.available_bytes = available_bytes
        have = "unknown" if not np.isfinite(available_bytes) else f"{available_bytes / MIB:.0f}"
        super().__init__(
            f"region {region!r}: a new weight set needs about {needed_bytes / MIB:.0f} MiB and "
            f"this server has {have} MiB left; retry with a setting already computed (the "
            "defaults) or give the server more memory"
        )


class RegionRouter(RegionLookup, RouteEvaluator):
    """Routing state of one region: turn graph, snapping index, cached weight sets; the
    orchestration of a query (:meth:`route`). Snapping and lookups are
    :class:`~app.routing.lookup.RegionLookup`'s, evaluation
    :class:`~app.routing.evaluation.RouteEvaluator`'s.

    U-turns are allowed only at dead ends (where they are the only way on), as a stop.
    """

    max_accel_step_mps2: float = MAX_ACCEL_STEP_MPS2
    p_red_step: float = P_RED_STEP
    tree_search_max_edges: int = TREE_SEARCH_MAX_EDGES

    def __init__(self, region: RegionGraph) -> None:
        # Plain ndarray views of the memory-mapped arrays: np.memmap's __getitem__ costs
        # ~1 µs per scalar access, which the per-edge work of plans and snaps adds up. A
        # region small enough for its endpoint tables to be filled in the background
        # (ENDPOINT_PREFILL_EDGES) is copied instead: that thread reads outside any request,
        # so a cache file truncated under the server must not fault it (SIGBUS) before the
        # next request's check refuses the region; its copy is a few MiB.
        self.source = region
        own = np.array if region.n_edges <= ENDPOINT_PREFILL_EDGES else np.asarray
        region = RegionGraph(region.name, {k: own(v) for k, v in region.arrays.items()},
                             region.meta)  # fmt: skip
        self.region = region
        r = region
        out_deg = np.diff(r.node_out_ptr)
        dead_end = out_deg[r.edge_v[r.turn_from_edge]] == 1
        self.turn_ids = np.flatnonzero(~r.turn_uturn | dead_end)
        self.graph = TurnGraph(
            r.turn_from_edge[self.turn_ids], r.turn_to_edge[self.turn_ids], n_vertices=r.n_edges
        )
        self._init_lookup()
        # Edges ending at a conditional stop (signal, give-way): red and green differ there.
        self._conditional_end = np.isin(r.edge_end_stop,
                                        (STOP_SIGNAL, STOP_GIVE_WAY, STOP_ROUNDABOUT))  # fmt: skip
        n_sets = int(WEIGHT_CACHE_BYTES // (SET_BYTES_PER_ARC * max(self.graph.n_arcs, 1)))
        self.weight_sets: SingleFlight[WeightBundle] = SingleFlight(
            max(2, min(WEIGHT_CACHE_SIZE, n_sets)), name=f"weights-{region.name}"
        )
        self._hierarchy: hier.Hierarchy | None = None
        self._length_h: hier.CustomizedHierarchy | None = None
        self._hierarchy_lock = threading.Lock()
        self._route_slots = threading.BoundedSemaphore(ROUTES_AT_ONCE)

    def set_bytes(self) -> float:
        """Memory a new weight set takes, about (:data:`SET_BYTES_PER_ARC`), plus the
        transient working arrays of its computation."""
        return SET_BYTES_PER_ARC * self.graph.n_arcs + TRANSIENT_BYTES

    # ---------------------------------------------------------------- hierarchy
    @property
    def hierarchy(self) -> hier.Hierarchy:
        """The turn graph's contraction hierarchy (:mod:`app.routing.hierarchy`), built on
        first use. Its vertex order is read from, or once computed written to, the
        region's cache folder (:data:`CCH_ORDER_FILE`): the order is the slow part
        (minutes at 10^6 edges), the contraction seconds."""
        with self._hierarchy_lock:
            if self._hierarchy is None:
                r = self.region
                lat = 0.5 * (r.node_lat[r.edge_u] + r.node_lat[r.edge_v])
                lon = 0.5 * (r.node_lon[r.edge_u] + r.node_lon[r.edge_v])
                path = self._order_path()
                order = _read_order(path, r.n_edges)
                self._hierarchy = hier.build_hierarchy(self.graph, lat, lon, order=order)
                if order is None and path is not None:
                    _write_order(path, self._hierarchy.order)
            return self._hierarchy

    def _order_path(self):
        files = getattr(self.source, "cache_files", None)
        return None if files is None else files.directory / CCH_ORDER_FILE

    def length_hierarchy(self, length: Weighting) -> hier.CustomizedHierarchy:
        """The hierarchy customized by road length: one per region (no setting changes it)."""
        if self._length_h is None:
            self._length_h = self.hierarchy.customize(length)
        return self._length_h

    # ---------------------------------------------------------------- weights
    def weights(self, vehicle: Vehicle, options: RouteOptions) -> WeightBundle:
        """The weight sets for a vehicle, driver and signal case (computed once, then cached).

        ``max_accel`` and ``p_red`` are continuous; the set is computed at the nearest
        multiple of :data:`MAX_ACCEL_STEP_MPS2` and :data:`P_RED_STEP` (a request keeps
        its own values for the re-synthesis that ranks the routes), so a client sweeping
        a slider costs at most one set per step. Concurrent requests for a set not yet
        computed wait for one computation (:class:`~app.routing.flight.SingleFlight`).
        """
        accel = options.max_accel_mps2.quantized(self.max_accel_step_mps2)
        p_red = _quantize(options.p_red, self.p_red_step)
        key = (vehicle.name, accel, options.signals,
               p_red if options.signals == "expected" else None,
               options.vehicle_limits)  # fmt: skip

        def compute() -> WeightBundle:
            needed = self.set_bytes()
            available = available_memory_bytes()
            if needed > available:
                raise InsufficientMemoryError(self.region.name, needed, available)
            try:
                with bulk_allocations():
                    return _compute_set()
            except MemoryError as exc:  # the estimate was short: the same clear refusal
                raise InsufficientMemoryError(self.region.name, needed, available) from exc
            finally:
                trim_heap(force=True)  # its working arrays (~1 GiB at 10^6 edges) are free

        def _compute_set() -> WeightBundle:  # the options made only on a miss (replace: ~10 µs)
            return self._compute(vehicle, replace(options, max_accel_mps2=accel, p_red=p_red))

        return self.weight_sets.get(key, compute)

    def _compute(self, vehicle: Vehicle, options: RouteOptions) -> WeightBundle:
        r = self.region

        power = PredictivePower(vehicle)
        glider = vehicle.glider
        height_j = glider.mass_kg * G_MPS2 * r.node_elev_m[r.edge_v]
        w = compute_weights(
            r,
            options.driver,
            power,
            vehicle.accessory_w,
            turn_ids=self.turn_ids,
            signals=options.signals,
            p_red=options.p_red,
            traction=_traction(vehicle, options),
            potential_j=height_j,
        )
        to_edge = r.turn_to_edge[self.turn_ids]
        arc_e = (w.turn_energy_j[self.turn_ids] + w.edge_energy_j[to_edge]) / J_PER_KWH
        arc_t = w.turn_time_s[self.turn_ids] + w.edge_time_s[to_edge]
        # Physical potential at the end of each edge (docs/model.md §5): height and speed
        # energy. Propulsion is charged at ≥ 1× and regeneration credited at ≤ 1×, so it
        # leaves few arcs negative; Johnson's pass in reweight() removes the rest exactly.
        phi_j = height_j + 0.5 * glider.inertial_mass_kg * w.cruise_speed_mps**2
        energy = reweight(self.graph, arc_e, phi=phi_j / J_PER_KWH)
        time_s = reweight(self.graph, arc_t)
        length = reweight(self.graph, r.edge_length_m[to_edge])
        if r.n_edges <= ENDPOINT_PREFILL_EDGES:  # the route ends' tables, after the request
            fill = threading.Timer(0.1, w.ends.prefill, args=(r.n_edges,))
            fill.daemon = True
            fill.start()
        h = self.hierarchy
        energy_h, time_h = parallel.run_all(h.customize, (energy, time_s), pool="customize")
        return WeightBundle(w, energy, time_s, length, energy_h, time_h,
                            self.length_hierarchy(length))  # fmt: skip

    # ---------------------------------------------------------------- routing
    def _with_copies(self, s: Snap) -> Snap:
        """``s`` with the restricted copies of its end edges (app/graph/restrictions.py): a
        route arriving along a restricted manoeuvre's via edge arrives on its copy."""
        copies, pos = self.region.copies_of(s.end_edges)
        if not copies.size:
            return s
        offsets = tuple(np.asarray(s.end_offsets_m)[pos].tolist())
        return replace(s, end_edges=s.end_edges + tuple(copies.tolist()),
                       end_offsets_m=s.end_offsets_m + offsets)  # fmt: skip

    def route(
        self,
        origin: Snap,
        destination: Snap,
        vehicle: Vehicle,
        options: RouteOptions,
    ) -> tuple[list[EvaluatedRoute], dict[str, float]]:
        """Candidate routes between two snapped points, ranked by re-synthesized energy.

        Returns up to ``options.k`` routes sorted by ``energy_j``, each a different
        path (:func:`select_routes`), whose ``flags`` mark ``eco`` (least energy),
        ``fastest`` (least TTT among the candidates evaluated) and ``pareto``
        (efficient in energy and TTT), and the eco route's saving and time penalty
        against the fastest and the length they share (:func:`route_summary`). How wide
        the candidates are searched depends on k (:func:`candidate_plan`: k = 1 only
        the energy and time optima and the shortest path).

        Raises
        ------
        RouteNotFoundError
            If no path joins the two points, or they snapped to one point.
        """
        if same_point(origin, destination):
            msg = "origin and destination snap to the same point of the road network"
            raise RouteNotFoundError(msg)
        if not (origin.start_edges and destination.end_edges):  # a node no edge leaves/enters
            msg = "no drivable path joins the origin and the destination"
            raise RouteNotFoundError(msg)
        with timing.span("weights"):  # before a slot: a new setting takes seconds
            bundle = self.weights(vehicle, options)
        while not self._route_slots.acquire(timeout=0.05):  # the request's budget runs on
            deadline.check("waiting for the router")
        try:
            return self._route(origin, destination, bundle, vehicle, options)
        finally:
            self._route_slots.release()
            trim_heap()

    def _route(
        self,
        origin: Snap,
        destination: Snap,
        bundle: WeightBundle,
        vehicle: Vehicle,
        options: RouteOptions,
    ) -> tuple[list[EvaluatedRoute], dict[str, float]]:
        deadline.check("searching routes")
        t_search = time.perf_counter()
        destination = self._with_copies(destination)
        L = self.region.edge_length_m
        # Where routes start and end (the end-offset rule, app/routing/snap.py): never on
        # an edge driven for zero length, so two candidates are two different paths.
        src = np.asarray(origin.start_edges, dtype=np.int64)
        dst = np.asarray(destination.end_edges, dtype=np.int64)
        s_e, s_t = self.endpoint_costs(bundle.weights, src, origin.start_offsets_m, start=True)
        t_e, t_t = self.endpoint_costs(bundle.weights, dst, destination.end_offsets_m,
                                       start=False)  # fmt: skip
        # The same start and end weights (J, s) per snapped edge, for the additive costs.
        s_ends = dict(zip(origin.start_edges, zip(s_e.tolist(), s_t.tolist(), strict=True),
                          strict=True))  # fmt: skip
        d_ends = dict(zip(destination.end_edges, zip(t_e.tolist(), t_t.tolist(), strict=True),
                          strict=True))  # fmt: skip
        s_e, t_e = s_e / J_PER_KWH, t_e / J_PER_KWH  # the energy weighting is in kWh
        s_offset = dict(zip(origin.start_edges, origin.start_offsets_m, strict=True))
        d_offset = dict(zip(destination.end_edges, destination.end_offsets_m, strict=True))
        # A vertex that is both source and target is a route by itself only where the
        # destination lies ahead of the origin on it; those are added directly.
        shared = sorted(set(s_offset) & set(d_offset))
        direct = [e for e in shared if d_offset[e] >= s_offset[e]]
        plan = candidate_plan(options.k)
        trees: dict = {}  # the via method's shortest-path trees, for deviations
        slack = 0.0
        trees_fit = self.region.n_edges <= self.tree_search_max_edges
        try:
            near: list = []
            pool: list = []
            if (plan.n_diverse > 0 or plan.deviation_rounds > 0) and trees_fit:  # both trees
                pool = via_alternatives(bundle.energy, src, dst, source_costs=s_e,
                                        target_costs=t_e, n_routes=plan.n_diverse,
                                        max_overlap=POOL_OVERLAP, near_out=near,
                                        n_near=plan.n_near, vertex_length_m=L,
                                        trees_out=trees)  # fmt: skip
                # The energy optimum, exact, from the via method's forward tree.
                eco = path_in_tree(bundle.energy, trees["d_f"], trees["pred_f"], src, dst,
                                   source_costs=s_e, target_costs=t_e,
                                   allow_single_vertex=False)  # fmt: skip
            else:  # the exact energy optimum from the hierarchy, no tree
                eco = hier.shortest_path(bundle.energy_h, src, dst, source_costs=s_e,
                                         target_costs=t_e, allow_single_vertex=False)  # fmt: skip
                if plan.n_diverse > 0:  # a large region: via vertices of the hierarchy
                    pool = hier.via_alternatives(bundle.energy_h, src, dst, source_costs=s_e,
                                                 target_costs=t_e, vertex_length_m=L,
                                                 n_routes=plan.n_diverse,
                                                 max_overlap=POOL_OVERLAP)  # fmt: skip
            # The exact time and length optima, from the hierarchy.
            fastest = hier.shortest_path(bundle.time_h, src, dst, source_costs=s_t,
                                         target_costs=t_t, allow_single_vertex=False)  # fmt: skip
            slack = DEVIATION_SLACK * max(abs(eco.cost), SAVING_FLOOR_J / J_PER_KWH)
            found = [eco, *pool, *near, fastest]
            if plan.shortest:  # what the fitted weights may misjudge (module docstring)
                found.append(hier.shortest_path(bundle.length_h, src, dst,
                                                allow_single_vertex=False))  # fmt: skip
        except NoRouteError:
            found = []
        paths = [[int(v) for v in c.vertices] for c in found] + [[e] for e in direct]
        timing.add("search", time.perf_counter() - t_search)
        if not paths:
            msg = "no drivable path joins the origin and the destination"
            raise RouteNotFoundError(msg)

        deadline.check("re-synthesizing candidates")
        sections = SectionCache()  # stop-to-stop sections the candidates share
        seen: set[tuple[int, ...]] = set()

        def resynthesize(batch: list[list[int]]) -> list[EvaluatedRoute]:
            new = []
            for edges in batch:
                if tuple(edges) not in seen:
                    seen.add(tuple(edges))
                    new.append(PathSpec(edges, s_offset[edges[0]], d_offset[edges[-1]]))
            with timing.span("synthesis"):
                return self.evaluate_paths(new, vehicle, options, sections=sections)

        evaluated = resynthesize(paths)
        # Search once more around the route the end-to-end ranking prefers: its one-arc
        # deviations (Yen's next candidates after it) that the additive trees rank close;
        # again around a deviation that won, up to DEVIATION_ROUNDS times.
        best = min(evaluated, key=rank_key)
        deviated: set[tuple[int, ...]] = set()
        for _ in range(plan.deviation_rounds if trees and plan.deviation_pool > 0 else 0):
            deadline.check("re-synthesizing deviations")
            ranked = sorted(evaluated, key=rank_key)
            bases = [ev for ev in ranked if tuple(ev.edges) not in deviated][:DEVIATION_BASES]
            batch = []
            t_search = time.perf_counter()
            for base in bases:
                deviated.add(tuple(base.edges))
                route_path = Path(vertices=np.asarray(base.edges, dtype=np.int64),
                                  arcs=np.zeros(0, dtype=np.int64), cost=0.0)  # fmt: skip
                devs = deviations(bundle.energy, trees, route_path,
                                  n_routes=plan.deviation_pool, slack=slack,
                                  n_entries=plan.entry_pool)  # fmt: skip
                batch += [[int(v) for v in dev.vertices] for dev in devs]
            timing.add("search", time.perf_counter() - t_search)
            evaluated += resynthesize(batch)
            new_best = min(evaluated, key=rank_key)
            if new_best is best:
                break
            best = new_best
        deadline.check("evaluating the chosen routes")
        with timing.span("summary"):
            summary = route_summary(evaluated, self.region)
            dropped: dict[str, int] = {}
            chosen = select_routes(evaluated, options.k, self.region, dropped=dropped)
            summary["fastest"] = min(evaluated, key=_fastest_key)
            summary["candidates"] = len(evaluated)
            summary["dropped_shared"] = dropped.get("shared", 0)
        with timing.span("energy"):
            prepare_totals([s for ev in chosen for _, secs, _ in ev.case_sections for s in secs])
            for ev in chosen:  # only the routes returned need the full powertrain (and these)
                self.complete(ev)
                add_battery(ev, vehicle, options)
                ev.additive_energy_j, ev.additive_time_s = self.additive_cost(
                    bundle, ev.edges, ev.start_offset_m, ev.end_offset_m,
                    ends=(s_ends[ev.edges[0]], d_ends[ev.edges[-1]]),
                )  # fmt: skip
            chosen.sort(key=rank_key)  # those the battery reaches first
        return chosen, summary


def _read_order(path, n_vertices: int) -> np.ndarray | None:
    """A hierarchy order saved at ``path``, or None where there is none that fits."""
    if path is None:
        return None
    try:
        order = np.load(path, allow_pickle=False)
    except (OSError, ValueError):
        return None
    if order.shape != (n_vertices,) or not np.array_equal(np.sort(order), np.arange(n_vertices)):
        return None  # not a permutation of this region's vertices: recomputed
    return order


def _write_order(path, order: np.ndarray) -> None:
    """Save a hierarchy order atomically beside the cache; a read-only cache keeps none."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            np.save(fh, np.asarray(order))
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _quantize(value: float, step: float) -> float:
    """``value`` at the nearest multiple of ``step`` (``step`` 0: unchanged)."""
    return value if step <= 0 else round(round(value / step) * step, 10)


def _fastest_key(ev: EvaluatedRoute) -> tuple[bool, float, float]:
    return (not ev.feasible, ev.ttt_s, ev.energy_j)


def select_routes(
    evaluated: list[EvaluatedRoute],
    k: int,
    region: RegionGraph | None = None,
    *,
    dropped: dict[str, int] | None = None,
) -> list[EvaluatedRoute]:
    """Keep the eco and the fastest route and fill up to ``k`` by energy; flag each.

    A route the vehicle cannot drive (a stall) ranks after every one it can. The routes
    added beside the eco and the fastest share at most :data:`ROUTE_OVERLAP` of the
    shorter one's length with every route kept (:func:`shared_length_m`; the eco and the
    fastest may be close, :func:`route_summary` says how close); that needs the routes'
    ``region`` (the router passes it; without it, as for hand-made routes, no route is
    held back). ``dropped``, if given, gets ``shared``: how many candidates were held
    back so.
    """
    by_energy = sorted(evaluated, key=rank_key)
    held = 0
    eco = by_energy[0]
    fastest = min(evaluated, key=_fastest_key)
    chosen = [eco] if k == 1 else [eco] + ([fastest] if fastest is not eco else [])
    # What each kept route drives of every road edge, [lo, hi] m (none: lo > hi), so a
    # candidate's shared length is a few array operations (~30 candidates per query).
    kept = [_driven_arrays(c, region) for c in chosen] if k > 1 and region is not None else []
    for ev in by_energy:
        if len(chosen) >= k:
            break
        if any(ev is c for c in chosen):
            continue
        if region is None:
            chosen.append(ev)
            continue
        e, lo, hi = _driven(ev, region)
        if all(_shared_m(e, lo, hi, klo, khi) <= ROUTE_OVERLAP * min(ev.distance_m, c.distance_m)
               for c, (klo, khi) in zip(chosen, kept, strict=True)):  # fmt: skip
            chosen.append(ev)
            kept.append(_driven_arrays(ev, region))
        else:
            held += 1
    if dropped is not None:
        dropped["shared"] = held
    chosen.sort(key=rank_key)
    mask = pareto_mask(np.array([c.energy_j for c in chosen]), np.array([c.ttt_s for c in chosen]))
    for c, m in zip(chosen, mask, strict=True):
        c.flags = {"eco": c is eco, "fastest": c is fastest, "pareto": bool(m)}
    return chosen


ROUTE_OVERLAP = 0.8
"""Largest share of the shorter route's length an alternative returned beside the eco and
the fastest route drives in common with any other route returned."""


def _driven(ev: EvaluatedRoute, region: RegionGraph):
    """A route's road edges (a restricted copy is its road edge) and the part of each it
    drives, [lo, hi] m from the edge's start."""
    e = region.edge_original[np.asarray(ev.edges, dtype=np.int64)]
    lo = np.zeros(e.size)
    hi = region.edge_length_m[e].astype(np.float64)
    lo[0] = ev.start_offset_m
    hi[-1] = ev.end_offset_m
    return e, lo, hi


def _driven_arrays(ev: EvaluatedRoute, region: RegionGraph):
    """:func:`_driven` over all the region's edges (lo > hi where it drives none)."""
    e, lo, hi = _driven(ev, region)
    all_lo, all_hi = np.ones(region.n_edges), np.zeros(region.n_edges)
    all_lo[e], all_hi[e] = lo, hi
    return all_lo, all_hi


def _shared_m(e, lo, hi, other_lo, other_hi) -> float:
    both = np.minimum(hi, other_hi[e]) - np.maximum(lo, other_lo[e])
    return float(both[both > 0.0].sum())


def shared_length_m(a: EvaluatedRoute, b: EvaluatedRoute, region: RegionGraph) -> float:
    """Length two routes drive in common, m: on each road edge both use, the overlap of
    the parts they drive (a route drives its first edge from its start offset, its last
    one up to its end offset, the others whole)."""
    e, lo, hi = _driven(a, region)
    return _shared_m(e, lo, hi, *_driven_arrays(b, region))


def shared_fraction(a: EvaluatedRoute, b: EvaluatedRoute, region: RegionGraph) -> float:
    """:func:`shared_length_m` as a share of the shorter route's length (1 for two routes
    of zero length)."""
    shorter = min(a.distance_m, b.distance_m)
    return shared_length_m(a, b, region) / shorter if shorter > 0 else 1.0


SAVING_FLOOR_J = 0.1 * J_PER_KWH
"""Energy savings are relative to max(|fastest|, 0.1 kWh): a downhill route's net energy
can be near zero, and a percentage of nearly nothing says nothing."""


def route_summary(
    evaluated: list[EvaluatedRoute], region: RegionGraph | None = None
) -> dict[str, float]:
    """Energy saving and time penalty (%) of the least-energy route against the fastest, and
    (given the routes' ``region``) the share of the shorter one's length (%) they drive in
    common (100: the eco route is the fastest) and how many road edges one drives that
    the other does not (``eco_fastest_edges_apart``).

    The saving is relative to ``max(|E_fastest|, 0.1 kWh)`` (:data:`SAVING_FLOOR_J`).
    """
    eco = min(evaluated, key=rank_key)
    fastest = min(evaluated, key=_fastest_key)
    saving = 100.0 * (fastest.energy_j - eco.energy_j) / max(abs(fastest.energy_j), SAVING_FLOOR_J)
    penalty = 100.0 * (eco.ttt_s - fastest.ttt_s) / fastest.ttt_s if fastest.ttt_s else 0.0
    out = {"eco_saving_pct": saving, "time_penalty_pct": penalty}
    if region is not None:
        out["eco_fastest_shared_pct"] = 100.0 * shared_fraction(eco, fastest, region)
        a, b = (set(region.edge_original[np.asarray(r.edges)].tolist()) for r in (eco, fastest))
        out["eco_fastest_edges_apart"] = len(a ^ b)
    return out


__all__ = [  # what callers import from here; the types live in their own modules
    "EvaluatedRoute", "InsufficientMemoryError", "OffsetError", "RegionRouter", "RouteBattery",
    "RouteNotFoundError", "RouteOptions", "WeightBundle", "add_battery", "predictive_energy_j",
    "rank_key", "route_summary", "select_routes", "shared_fraction", "shared_length_m",
]  # fmt: skip

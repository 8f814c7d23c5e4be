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
from dataclasses import dataclass, field, replace

import numpy as np

from app import deadline, parallel, timing
from app.energy import PredictivePower, Vehicle
from app.energy.battery import soc_along
from app.energy.limits import traction_limits
from app.graph.build import STOP_GIVE_WAY, STOP_ROUNDABOUT, STOP_SIGNAL
from app.graph.region import RegionGraph
from app.memory import available_memory_bytes, bulk_allocations, trim_heap
from app.profile import SpeedProfile
from app.routing import hierarchy as hier
from app.routing.alternatives import deviations, pareto_mask, via_alternatives
from app.routing.flight import SingleFlight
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
    Section,
    SectionCache,
    cumulative_energy_j,
    evaluate_sections,
    join_sections,
    path_summaries,
    prepare_totals,
    section_steps,
    section_totals,
)
from app.routing.snap import (
    MAX_SNAP_M,
    Snap,
    build_segment_index,
    edge_coords_between,
    same_point,
    snap,
)
from app.routing.weights import (
    ENDPOINT_PREFILL_EDGES,
    SIGNAL_MODES,
    Weights,
    compute_weights,
)
from app.synthesis import DriverModel
from app.synthesis.driver import DEFAULT_MAX_ACCEL, MaxAccel

J_PER_KWH = 3.6e6
G_MPS2 = 9.80665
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
class RouteOptions:
    """What a route request may vary (all optional in the HTTP contract).

    ``max_accel_mps2`` is a :class:`~app.synthesis.driver.MaxAccel` (a plain number is
    taken as one, checked against its bounds) and is passed as such to the weights and the
    re-synthesis.
    """

    max_accel_mps2: MaxAccel = DEFAULT_MAX_ACCEL
    signals: str = "red"
    p_red: float = 0.5
    k: int = 3
    dt_s: float = 0.1
    vehicle_limits: bool = True
    """Cap the driver's wish by what the vehicle can deliver (False: the thesis's wish alone)."""
    soc_start_pct: float | None = None
    """State of charge at the start, % of the usable capacity (None: no battery figures)."""
    soc_reserve_pct: float = 10.0
    """The least SoC a route may reach and be ``reachable``, %."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_accel_mps2", MaxAccel(self.max_accel_mps2))
        soc = self.soc_start_pct
        if soc is not None and not 0.0 <= soc <= 100.0:
            msg = f"soc_start_pct must be within 0..100, got {soc}"
            raise ValueError(msg)
        if not 0.0 <= self.soc_reserve_pct <= 100.0:
            msg = f"soc_reserve_pct must be within 0..100, got {self.soc_reserve_pct}"
            raise ValueError(msg)
        if soc is not None and self.soc_reserve_pct > soc:
            msg = f"soc_reserve_pct {self.soc_reserve_pct} is above soc_start_pct {soc}"
            raise ValueError(msg)
        if self.signals not in SIGNAL_MODES:
            msg = f"signals must be one of {', '.join(SIGNAL_MODES)}, got {self.signals!r}"
            raise ValueError(msg)
        if not 0.0 <= self.p_red <= 1.0:
            msg = f"p_red must be in [0, 1], got {self.p_red}"
            raise ValueError(msg)
        if not 1 <= self.k <= 10:
            msg = f"k must be between 1 and 10, got {self.k}"
            raise ValueError(msg)

    @property
    def driver(self) -> DriverModel:
        """The driver these options describe (the Calibrated Hill Model at ``max_accel``)."""
        return self.max_accel_mps2.driver()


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


class OffsetError(ValueError):
    """An end offset off its edge (``field`` names it: ``start_offset_m``, ``end_offset_m``)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class RegionRouter:
    """Routing state of one region: turn graph, snapping index, cached weight sets.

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
        self.index = build_segment_index(region)
        self.piece_ptr = np.searchsorted(self.index.edge, np.arange(r.n_edges + 1))
        # Edges ending at a conditional stop (signal, give-way): red and green differ there.
        self._conditional_end = np.isin(r.edge_end_stop,
                                        (STOP_SIGNAL, STOP_GIVE_WAY, STOP_ROUNDABOUT))  # fmt: skip
        self.bbox = region.bbox  # a reduction over all geometry: once, not per request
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

    # ---------------------------------------------------------------- snapping
    def snap(self, lon: float, lat: float, *, max_distance_m: float = MAX_SNAP_M) -> Snap:
        return snap(self.index, lon, lat, max_distance_m=max_distance_m)

    def contains(self, lon: float, lat: float, *, margin_deg: float = 0.01) -> bool:
        w, s, e, n = self.bbox
        return w - margin_deg <= lon <= e + margin_deg and s - margin_deg <= lat <= n + margin_deg

    # ---------------------------------------------------------------- paths and nodes
    def node_ids(self, edges: list[int]) -> list[int]:
        """OSM node ids along a path: the first edge's start, then every edge's end."""
        r = self.region
        e = np.asarray(edges, dtype=np.int64)
        return r.node_osmid[np.concatenate((r.edge_u[e[:1]], r.edge_v[e]))].tolist()

    def path_coordinates(
        self, edges: list[int], start_offset_m: float, end_offset_m: float
    ) -> list[list[float]]:
        """[lon, lat] vertices of a path, its first and last edges cut at the offsets."""
        return self.path_lonlat(edges, start_offset_m, end_offset_m).tolist()

    def path_lonlat(self, edges: list[int], start_offset_m: float, end_offset_m: float
                    ) -> np.ndarray:  # fmt: skip
        """:meth:`path_coordinates` as an array of shape (n, 2), degrees."""
        r = self.region
        road = r.edge_original  # the snapping index holds road edges, not restricted copies
        first = edge_coords_between(
            self.index, self.piece_ptr, road[edges[0]], start_offset_m,
            end_offset_m if len(edges) == 1 else float(r.edge_length_m[edges[0]]),
        )  # fmt: skip
        if len(edges) == 1:
            return np.array(first, dtype=np.float64).reshape(-1, 2)
        last = edge_coords_between(self.index, self.piece_ptr, road[edges[-1]], 0.0, end_offset_m)
        # Inner edges: their whole geometry, each without its first point (the shared node).
        inner = np.asarray(edges[1:-1], dtype=np.int64)
        lo, hi = r.geom_ptr[inner] + 1, r.geom_ptr[inner + 1]
        n = hi - lo
        idx = np.repeat(lo - np.concatenate(([0], np.cumsum(n)[:-1])), n) + np.arange(n.sum())
        parts = (np.array(first, dtype=np.float64).reshape(-1, 2),
                 np.column_stack((r.geom_lon[idx], r.geom_lat[idx])).astype(np.float64),
                 np.array(last[1:], dtype=np.float64).reshape(-1, 2))  # fmt: skip
        return np.concatenate(parts)

    def find_edge(self, u_osm: int, v_osm: int, key: int | None = None) -> int | None:
        """Index of the edge ``u → v`` (OSM ids; the given key, else the shortest), or None."""
        r = self.region
        ids = np.array([u_osm, v_osm], dtype=np.int64)
        pos = np.minimum(np.searchsorted(r.node_osmid, ids), r.n_nodes - 1)
        if np.any(r.node_osmid[pos] != ids):
            return None
        out = np.arange(r.node_out_ptr[pos[0]], r.node_out_ptr[pos[0] + 1])
        cand = out[r.edge_v[out] == pos[1]]
        if key is not None:
            cand = cand[r.edge_key[cand] == key]
        return int(cand[np.argmin(r.edge_length_m[cand])]) if cand.size else None

    def edges_from_nodes(self, osm_ids: list[int]) -> list[int]:
        """The edges joining consecutive OSM nodes (the shortest of parallel edges).

        Raises
        ------
        LookupError
            Naming the first node that is not in the graph, or the first consecutive
            pair that no edge joins.
        """
        r = self.region
        ids = np.asarray(osm_ids, dtype=np.int64)
        pos = np.searchsorted(r.node_osmid, ids)
        pos_c = np.minimum(pos, r.n_nodes - 1)
        missing = r.node_osmid[pos_c] != ids
        if missing.any():
            i = int(np.flatnonzero(missing)[0])
            msg = f"node {int(ids[i])} (position {i}) is not in region {r.name!r}"
            raise LookupError(msg)
        edges = []
        for i in range(len(pos) - 1):
            u, v = int(pos[i]), int(pos[i + 1])
            out = np.arange(r.node_out_ptr[u], r.node_out_ptr[u + 1])
            cand = out[r.edge_v[out] == v]
            if cand.size == 0:
                msg = (
                    f"no edge joins node {int(ids[i])} to node {int(ids[i + 1])} "
                    f"(positions {i} and {i + 1})"
                )
                raise LookupError(msg)
            edges.append(int(cand[np.argmin(r.edge_length_m[cand])]))
        return r.lift_path(edges)

    def edge_keys(self, edges: list[int]) -> list[list[int]]:
        """``[u, v, key]`` of each edge (OSM node ids and the parallel-edge key): a path
        exactly, where parallel edges make ``nodes`` ambiguous."""
        r = self.region
        e = r.edge_original[np.asarray(edges, dtype=np.int64)]  # a restricted copy: its road
        return np.column_stack(
            (r.node_osmid[r.edge_u[e]], r.node_osmid[r.edge_v[e]], r.edge_key[e])
        ).tolist()

    def edges_from_keys(self, keys: list[tuple[int, int, int]]) -> list[int]:
        """The edges named by ``[u, v, key]`` triples (:meth:`edge_keys`), checked to form
        a path.

        Raises
        ------
        LookupError
            Naming the first triple that is no edge of the region, or the first two
            consecutive edges that do not meet (one must end where the next starts).
        """
        r = self.region
        edges = []
        for i, (u, v, key) in enumerate(keys):
            e = self.find_edge(int(u), int(v), int(key))
            if e is None:
                msg = f"edge {i} ({u} -> {v}, key {key}) is not in region {r.name!r}"
                raise LookupError(msg)
            if edges and r.edge_v[edges[-1]] != r.edge_u[e]:
                msg = f"edge {i} ({u} -> {v}) does not start where edge {i - 1} ends"
                raise LookupError(msg)
            edges.append(e)
        return r.lift_path(edges)

    def check_offsets(self, edges: list[int], start_offset_m: float, end_offset_m: float) -> None:
        """Refuse end offsets that leave the path's end edges, or drive one for nothing.

        The end-offset rule (:mod:`app.routing.snap`): a path starts on its first edge at
        ``start_offset_m`` (m from the edge's start) and ends on its last at
        ``end_offset_m``; each end edge must be driven for some length, or the path would
        turn onto (off) an edge at its own end node.

        Raises
        ------
        OffsetError
            Naming the offset (``field``) and what is wrong with it.
        """
        L = self.region.edge_length_m
        first, last = float(L[edges[0]]), float(L[edges[-1]])
        if not 0.0 <= start_offset_m < first:
            msg = f"start_offset_m {start_offset_m} must be in [0, {first}) m: the first edge"
            raise OffsetError("start_offset_m", msg)
        if not 0.0 < end_offset_m <= last:
            msg = f"end_offset_m {end_offset_m} must be in (0, {last}] m: the last edge"
            raise OffsetError("end_offset_m", msg)
        if len(edges) == 1 and end_offset_m <= start_offset_m:
            msg = f"end_offset_m {end_offset_m} must be after start_offset_m {start_offset_m}"
            raise OffsetError("end_offset_m", msg)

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
        conditional = self._conditional_end[edges[:-1]].any()
        if options.signals == "red" or not conditional:
            return [(1.0, options.signals != "green")]
        if options.signals == "green":
            return [(1.0, False)]
        return [(options.p_red, True), (1.0 - options.p_red, False)]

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


def _quantize(value: float, step: float) -> float:
    """``value`` at the nearest multiple of ``step`` (``step`` 0: unchanged)."""
    return value if step <= 0 else round(round(value / step) * step, 10)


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

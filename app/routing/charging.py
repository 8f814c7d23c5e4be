"""Charging stops: the trip that a start charge cannot make, with stops that make it.

The model (docs/charging.md):

* **Where it may stop.** The region's charging stations (app/graph/stations.py) with a
  connector the vehicle has, in a corridor around the trip (within
  :data:`CORRIDOR_SHARE` of its length, at least :data:`CORRIDOR_MIN_M`, of the straight
  origin–destination segment), the :data:`MAX_CANDIDATES` nearest to it.
* **Legs.** Between the origin, those stations and the destination, each leg is the
  exact least-energy path of the router's hierarchy, priced by the router's additive
  weights (energy J and time s, from rest to rest: a stop at a station is a stop). The SoC
  a leg needs is its energy's highest running sum over the usable capacity (a leg that
  climbs and then descends needs its climb), and it arrives with its net energy taken.
* **Charging.** At a station the vehicle charges from its arrival SoC to any higher
  one, at ``min(station power, the vehicle's AC or DC curve at that SoC)``, in the time
  that curve integrates to, plus :data:`STOP_OVERHEAD_S` per stop.
* **The search** is a shortest path over (point, SoC in steps of :data:`SOC_STEP_PCT`)
  states: at a station charge one step, and once charged there (or from the origin)
  drive a leg whose need keeps the SoC at or above the reserve; SoCs are rounded down
  after each leg (never optimistic). It is exact for that model: the plan of least
  total time (driving + charging) or, with ``objective="energy"``, of least driving
  energy (then least time).

The plan's legs are then re-synthesized and their state of charge integrated with the
full model (:func:`app.routing.router.add_battery`), charging at each stop to the planned
departure SoC; if a leg falls below the reserve there (the additive weights are ~1 %
off the full model), the plan is made again with the reserve raised by the shortfall.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from app.energy import Vehicle
from app.graph.stations import DC_CONNECTORS, Station
from app.routing import hierarchy as hier
from app.routing.router import (
    J_PER_KWH,
    EvaluatedRoute,
    RegionRouter,
    RouteBattery,
    RouteOptions,
    WeightBundle,
    add_battery,
)
from app.routing.search import NoRouteError
from app.routing.snap import Snap

SOC_STEP_PCT = 0.5
"""The search's SoC resolution, % (docs/charging.md measures the gap to 0.1 %)."""
STOP_OVERHEAD_S = 120.0
"""Time a charging stop costs beyond the charging: parking, plugging in and out, s
(assumed)."""
CORRIDOR_SHARE = 0.25
CORRIDOR_MIN_M = 5_000.0
MAX_CANDIDATES = 24
"""Stations the search considers for one trip (the nearest to the straight trip)."""
REPLANS = 3


class NoChargingPlan(LookupError):
    """No sequence of stops gets the vehicle there (the message says why)."""


@dataclass(frozen=True)
class Charger:
    """How a vehicle charges at a station: the connector, the station's power (W) and the
    cumulative time to charge from 0 % to each SoC step (s)."""

    station: Station
    connector: str
    station_w: float
    to_step_s: np.ndarray

    def seconds(self, soc_from_pct: float, soc_to_pct: float) -> float:
        steps = np.arange(self.to_step_s.size) * SOC_STEP_PCT
        return float(np.interp(soc_to_pct, steps, self.to_step_s)
                     - np.interp(soc_from_pct, steps, self.to_step_s))  # fmt: skip


@dataclass(frozen=True)
class ChargeStop:
    """One stop of a plan, as the full model drove it."""

    charger: Charger
    soc_arrive_pct: float
    soc_depart_pct: float
    charge_s: float
    energy_kwh: float  # into the battery
    at_edge: int = 0  # the route's first edge after the stop (the station is its tail node)
    at_m: float = 0.0  # distance from the origin, m


def charger_for(vehicle: Vehicle, station: Station) -> Charger | None:
    """The vehicle's best way to charge at ``station`` (None: no connector in common)."""
    if vehicle.charging is None:
        return None
    best = None
    for conn in vehicle.charging.connectors:
        kw = station.sockets.get(conn)
        if kw is None or math.isnan(kw):
            continue
        curve = vehicle.charging.dc if conn in DC_CONNECTORS else vehicle.charging.ac
        peak = min(kw * 1000.0, curve.peak_w)
        if best is None or peak > best[0]:
            best = (peak, conn, kw * 1000.0, curve)
    if best is None:
        return None
    _, conn, station_w, curve = best
    # Time per step at the power of the step's middle, summed from 0 %.
    mids = (np.arange(round(100.0 / SOC_STEP_PCT)) + 0.5) * SOC_STEP_PCT
    power_w = np.maximum(np.minimum(curve.power_at_w(mids), station_w), 1.0)
    step_j = vehicle.battery.usable_j * SOC_STEP_PCT / 100.0
    return Charger(station, conn, station_w, np.concatenate(([0.0], np.cumsum(step_j / power_w))))


@dataclass(frozen=True)
class _Leg:
    edges: list[int]
    start_offset_m: float
    end_offset_m: float
    energy_j: float
    peak_j: float  # highest running energy along it
    time_s: float


def _node_snap(rr: RegionRouter, node: int) -> Snap:
    r = rr.region
    return rr.snap(float(r.node_lon[node]), float(r.node_lat[node]), max_distance_m=1.0)


@dataclass(frozen=True)
class _End:
    """Where legs leave (or reach) a point: its edges, offsets and their end costs."""

    edges: np.ndarray
    offsets_m: tuple[float, ...]
    energy_j: np.ndarray
    time_s: np.ndarray


def _ends(rr: RegionRouter, bundle: WeightBundle, snap: Snap, *, start: bool) -> _End:
    """A point's end costs, once for all the legs that start (``start``) or end there."""
    edges = snap.start_edges if start else snap.end_edges
    offsets = snap.start_offsets_m if start else snap.end_offsets_m
    e = np.asarray(edges, dtype=np.int64)
    energy, time_s = rr.endpoint_costs(bundle.weights, e, offsets, start=start)
    return _End(e, tuple(offsets), energy, time_s)


def _leg(rr: RegionRouter, bundle: WeightBundle, a: _End, b: _End) -> _Leg | None:
    """The least-energy path from ``a`` to ``b`` and its additive costs, or None."""
    w = bundle.weights
    src, dst = a.edges, b.edges
    if not src.size or not dst.size:
        return None
    s_e, s_t, t_e, t_t = a.energy_j, a.time_s, b.energy_j, b.time_s
    try:
        path = hier.shortest_path(bundle.energy_h, src, dst, source_costs=s_e / J_PER_KWH,
                                  target_costs=t_e / J_PER_KWH,
                                  allow_single_vertex=False)  # fmt: skip
    except NoRouteError:
        return None
    edges = [int(v) for v in path.vertices]
    i0 = int(np.flatnonzero(src == edges[0])[0])
    i1 = int(np.flatnonzero(dst == edges[-1])[0])
    try:
        turns = rr.turn_ids[rr.graph.arc_ids(edges)]
    except ValueError:
        return None
    entered = np.asarray(edges[1:], dtype=np.int64)
    steps = np.concatenate(([s_e[i0]], w.turn_energy_j[turns] + w.edge_energy_j[entered],
                            [t_e[i1]]))  # fmt: skip
    running = np.cumsum(steps)
    time_s = float(s_t[i0] + t_t[i1] + w.turn_time_s[turns].sum() + w.edge_time_s[entered].sum())
    return _Leg(edges, float(a.offsets_m[i0]), float(b.offsets_m[i1]),
                float(running[-1]), float(max(running.max(), 0.0)), time_s)  # fmt: skip


def candidate_chargers(rr: RegionRouter, vehicle: Vehicle, origin: Snap,
                       destination: Snap) -> list[Charger]:  # fmt: skip
    """The stations the search considers (module docstring), nearest to the trip first."""
    lat0 = math.radians(0.5 * (origin.lat + destination.lat))
    kx, ky = 111_320.0 * math.cos(lat0), 110_540.0
    ax, ay = origin.lon * kx, origin.lat * ky
    bx, by = destination.lon * kx, destination.lat * ky
    length = math.hypot(bx - ax, by - ay)
    reach = max(CORRIDOR_MIN_M, CORRIDOR_SHARE * length)
    out = []
    for st in rr.region.stations:
        ch = charger_for(vehicle, st)
        if ch is None:
            continue
        px, py = st.lon * kx, st.lat * ky
        t = 0.0 if length == 0 else ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / length**2
        t = min(max(t, 0.0), 1.0)
        d = math.hypot(px - (ax + t * (bx - ax)), py - (ay + t * (by - ay)))
        if d <= reach:
            out.append((d, ch))
    out.sort(key=lambda x: x[0])
    return [ch for _, ch in out[:MAX_CANDIDATES]]


def _search(legs, chargers, n_points, usable_j, soc_start, reserve, objective):
    """The least-cost (point, SoC step) path from the origin (0) to the destination
    (``n_points - 1``); points 1..n-2 are ``chargers``. Returns the legs driven and, per
    stop, (point, arrival step, departure step), or None."""
    top = round(100.0 / SOC_STEP_PCT)
    start_b = math.floor(soc_start / SOC_STEP_PCT + 1e-9)
    dest = n_points - 1

    def key(energy_j, time_s):
        return (energy_j, time_s) if objective == "energy" else (time_s, energy_j)

    # state: (point, step, charging); label: (key, energy, time)
    best = {(0, start_b, False): key(0.0, 0.0)}
    parent = {}
    heap = [(key(0.0, 0.0), 0.0, 0.0, 0, start_b, False)]
    while heap:
        k, energy, time_s, p, b, charging = heapq.heappop(heap)
        if best.get((p, b, charging)) != k:
            continue
        if p == dest:
            return _unwind(parent, (p, b, charging))
        moves = []
        if 0 < p < dest and b < top:  # charge one step
            ch = chargers[p - 1]
            dt = float(ch.to_step_s[b + 1] - ch.to_step_s[b]) + (
                0.0 if charging else STOP_OVERHEAD_S
            )
            moves.append(((p, b + 1, True), energy, time_s + dt))
        soc = b * SOC_STEP_PCT
        # A station is a stop to charge at: no leg leaves it uncharged (passing it by is
        # the direct leg from the point before).
        for q, leg in legs.get(p, {}).items() if p == 0 or charging else ():
            if soc - 100.0 * leg.peak_j / usable_j < reserve - 1e-9:
                continue
            arrive = min(100.0, soc - 100.0 * leg.energy_j / usable_j)
            nb = math.floor(arrive / SOC_STEP_PCT + 1e-9)
            moves.append(((q, nb, False), energy + leg.energy_j, time_s + leg.time_s))
        for state, e2, t2 in moves:
            k2 = key(e2, t2)
            if state not in best or k2 < best[state]:
                best[state] = k2
                parent[state] = (p, b, charging)
                heapq.heappush(heap, (k2, e2, t2, *state))
    return None


def _unwind(parent, state):
    chain = [state]
    while chain[-1] in parent:
        chain.append(parent[chain[-1]])
    chain.reverse()
    drives, stops = [], []
    for (p, b, _), (q, nb, charging) in itertools.pairwise(chain):
        if q != p:
            drives.append((p, q))
        elif charging:
            if stops and stops[-1][0] == p and stops[-1][2] == b:
                stops[-1] = (p, stops[-1][1], nb)
            else:
                stops.append((p, b, nb))
    return drives, stops


def plan_charging(rr: RegionRouter, origin: Snap, destination: Snap, vehicle: Vehicle,
                  options: RouteOptions, *, objective: str = "time") -> tuple[
                      EvaluatedRoute, list[ChargeStop]]:  # fmt: skip
    """The trip from ``origin`` to ``destination`` with the charging stops that let it
    keep ``options.soc_reserve_pct`` from ``options.soc_start_pct`` (module docstring):
    the joined route (its ``battery`` over the whole trip, its ``flags["charging"]``)
    and its stops. Raises :class:`NoChargingPlan`."""
    if options.soc_start_pct is None:
        msg = "a charging plan needs soc_start_pct"
        raise NoChargingPlan(msg)
    if not rr.region.stations:
        msg = f"region {rr.region.name!r} has no charging station (OSM or a station file)"
        raise NoChargingPlan(msg)
    chargers = candidate_chargers(rr, vehicle, origin, destination)
    if not chargers:
        conn = ", ".join(vehicle.charging.connectors) if vehicle.charging else "none"
        msg = (f"no charging station near the trip has a connector of the vehicle's "
               f"({conn})")  # fmt: skip
        raise NoChargingPlan(msg)
    bundle = rr.weights(vehicle, options)
    snaps = [origin, *(_node_snap(rr, ch.station.node) for ch in chargers), destination]
    n = len(snaps)
    starts = [_ends(rr, bundle, snap, start=True) for snap in snaps[:-1]]
    ends = [None, *(_ends(rr, bundle, snap, start=False) for snap in snaps[1:])]
    legs: dict[int, dict[int, _Leg]] = {}
    for i in range(n - 1):
        for j in range(1, n):
            if i != j and not (i == 0 and j == n - 1):
                leg = _leg(rr, bundle, starts[i], ends[j])
                if leg is not None:
                    legs.setdefault(i, {})[j] = leg
    usable = vehicle.battery.usable_j
    reserve = options.soc_reserve_pct
    for _ in range(REPLANS):
        found = _search(legs, chargers, n, usable, options.soc_start_pct, reserve, objective)
        if found is None:
            msg = (f"no sequence of stops at the {len(chargers)} charging stations near the "
                   f"trip keeps the battery above the {options.soc_reserve_pct:g} % "
                   "reserve")  # fmt: skip
            raise NoChargingPlan(msg)
        route, stops, shortfall = _drive(rr, vehicle, options, legs, chargers, found)
        if shortfall <= 0.0:
            return route, stops
        reserve += shortfall + SOC_STEP_PCT
    msg = "the charging plan does not hold when driven with the full model"
    raise NoChargingPlan(msg)


def _drive(rr, vehicle, options, legs, chargers, found):
    """The plan's legs re-synthesized, charged at each stop to the planned departure SoC,
    joined into one route; and the most it falls below the reserve (≤ 0: never)."""
    drives, stop_steps = found
    depart = {p: nb * SOC_STEP_PCT for p, _, nb in stop_steps}
    soc = options.soc_start_pct
    reserve = options.soc_reserve_pct
    evaluated, stops = [], []
    shortfall = -math.inf
    at_edge, at_m = 0, 0.0
    for p, q in drives:
        leg = legs[p][q]
        if p in depart and depart[p] > soc + 1e-9:  # charge here, from what the last leg left
            ch = chargers[p - 1]
            charged_kwh = vehicle.battery.usable_j * (depart[p] - soc) / 100 / J_PER_KWH
            charge_s = STOP_OVERHEAD_S + ch.seconds(soc, depart[p])
            stops.append(ChargeStop(ch, soc, depart[p], charge_s, charged_kwh, at_edge, at_m))
            soc = depart[p]
        leg_options = replace(options, soc_start_pct=max(soc, 0.0), k=1,
                              soc_reserve_pct=min(reserve, max(soc, 0.0)))  # fmt: skip
        ev = rr.evaluate_path(leg.edges, vehicle, leg_options, start_offset_m=leg.start_offset_m,
                              end_offset_m=leg.end_offset_m)  # fmt: skip
        shortfall = max(shortfall, reserve - ev.battery.soc_min_pct)
        soc = ev.battery.soc_arrival_pct
        ev.additive_energy_j, ev.additive_time_s = leg.energy_j, leg.time_s
        evaluated.append(ev)
        at_edge += len(leg.edges)
        at_m += ev.distance_m
    return _join(evaluated, stops, options), stops, shortfall


def _join(legs: list[EvaluatedRoute], stops: list[ChargeStop], options: RouteOptions):
    """One route made of the legs (energies, times and lengths summed, charging apart)."""
    stop_counts: dict[str, int] = {}
    for ev in legs:
        for k, v in ev.stops.items():
            stop_counts[k] = stop_counts.get(k, 0) + v
    cases = []
    for ev in legs:  # the more likely signal case of each leg, for the profile
        _w, secs, meta = max(ev.case_sections, key=lambda c: c[0])
        cases.extend(secs)
    meta = {**legs[0].case_sections[0][2], "stops": len(cases)}
    additive = [ev.additive_energy_j for ev in legs]
    additive_s = [ev.additive_time_s for ev in legs]
    route = EvaluatedRoute(
        edges=[e for ev in legs for e in ev.edges],
        start_offset_m=legs[0].start_offset_m,
        end_offset_m=legs[-1].end_offset_m,
        energy_j=sum(ev.energy_j for ev in legs),
        energy_full_j=sum(ev.energy_full_j for ev in legs),
        tractive_j=sum(ev.tractive_j for ev in legs),
        ttt_s=sum(ev.ttt_s for ev in legs),
        distance_m=sum(ev.distance_m for ev in legs),
        stops=stop_counts,
        additive_energy_j=None if None in additive else float(sum(additive)),
        additive_time_s=None if None in additive_s else float(sum(additive_s)),
        feasible=all(ev.feasible for ev in legs),
        message="; ".join(ev.message for ev in legs if not ev.feasible),
        limited_s=sum(ev.limited_s for ev in legs),
        flags={"charging": True},
        case_sections=[(1.0, cases, meta)],
    )
    lows = [ev.battery.soc_min_pct for ev in legs]
    route.battery = RouteBattery(
        options.soc_start_pct, options.soc_reserve_pct, legs[-1].battery.soc_arrival_pct,
        min(lows), min(lows) >= options.soc_reserve_pct - 1e-9,
        sum(ev.battery.regen_lost_j for ev in legs),
    )  # fmt: skip
    route.charge_stops = stops
    route.soc_resets = [(stop.at_m, stop.soc_depart_pct) for stop in stops]
    return route


def route_with_charging(rr: RegionRouter, origin: Snap, destination: Snap, vehicle: Vehicle,
                        options: RouteOptions, *, objective: str = "time"):  # fmt: skip
    """:meth:`RegionRouter.route`, and when no route it returns keeps the reserve, the
    charging plan first (:func:`plan_charging`); every route gets ``charge_stops`` (none
    on a direct route). Without a plan the direct routes are returned, their ``message``
    saying why there is none."""
    routes, summary = rr.route(origin, destination, vehicle, options)
    for ev in routes:
        ev.charge_stops = []
    if any(ev.battery is not None and ev.battery.reachable for ev in routes):
        return routes, summary
    try:
        planned, _ = plan_charging(rr, origin, destination, vehicle, options, objective=objective)
    except NoChargingPlan as exc:
        for ev in routes:
            ev.message = "; ".join(m for m in (ev.message, f"no charging plan: {exc}") if m)
        return routes, summary
    return [planned, *routes][: options.k], summary


__all__ = ["ChargeStop", "Charger", "NoChargingPlan", "add_battery", "charger_for",
           "plan_charging", "route_with_charging"]  # fmt: skip

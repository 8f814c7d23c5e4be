"""Turn-by-turn guidance of an evaluated route: its maneuvers, in OSRM v5's vocabulary.

A route is a sequence of edges; a maneuver happens at the node between two of them when
the driver has to be told something there: a turn, a fork, a merge, a ramp, a
roundabout, the end of a road, a new street name. Each maneuver starts a *step* that runs
to the next one; a step's time and energy come from the route's synthesized profiles
(expected over its signal cases, so a leg's steps sum to its figures), its distance from
the edge lengths, its geometry from the route's polyline.

The rules follow OSRM's guidance (``osrm-backend/src/guidance`` and
``src/extractor/guidance``) in a simpler form, written here because no library computes
maneuvers from a routed path: an *obvious* continuation (the straightest way on, keeping
the road name) is not announced; a change of name without a turn is ``new name``; two
ways ahead both within :data:`FORK_DEG` of straight, neither keeping the name, are a
``fork``; a ``*_link`` joining a road that another edge also enters is a ``merge``;
entering a roundabout gives one ``roundabout`` step with the exit number (the exits
passed, counted as the ways leaving the ring, the one taken included).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.energy import Vehicle
from app.routing.evaluation import EvaluatedRoute
from app.routing.sections import cumulative_energy_j
from app.routing.snap import EARTH_RADIUS_M

STRAIGHT_DEG = 20.0
"""|turn| below which a maneuver's modifier is ``straight``."""
SLIGHT_DEG = 60.0
"""|turn| below which it is ``slight``; above :data:`SHARP_DEG` ``sharp``."""
SHARP_DEG = 140.0
UTURN_DEG = 170.0
OBVIOUS_DEG = 45.0
"""The straightest way on, keeping the road's name, within this of straight: no step."""
FORK_DEG = 45.0
BRIEF_NAME_M = 50.0
"""A name held for less than this, between two stretches of one street, is not said."""


@dataclass
class Maneuver:
    """One step's start: where, what (OSRM's ``type`` and ``modifier``), which way on."""

    x_m: float
    """Distance from the route's start, m."""
    type: str
    modifier: str | None
    bearing_before: int
    bearing_after: int
    name: str
    ref: str
    node: int | None = None
    exit: int | None = None
    bearings: list[int] | None = None
    """The bearings of the ways at the node (OSRM's intersection), clockwise from north."""
    entry: list[bool] | None = None
    in_index: int | None = None
    out_index: int | None = None


@dataclass
class Crossing:
    """A junction the route passes (OSRM's intersection): the roads at ``node``, their
    bearings from it clockwise from north (sorted), which the route could enter from the
    road it arrives on, and the indices of the road in and the road out."""

    x_m: float
    """Distance from the route's start, m."""
    node: int
    bearings: list[int]
    entry: list[bool]
    in_index: int
    out_index: int


@dataclass
class Step:
    """A maneuver and the travel to the next one (figures in SI units)."""

    maneuver: Maneuver
    distance_m: float
    duration_s: float
    energy_j: float
    lonlat: np.ndarray
    """(n, 2) geometry, degrees: from the maneuver to the next one."""
    crossings: list[Crossing] | None = None
    """The junctions passed after the maneuver's own, before the next maneuver."""


def bearing_deg(lon1, lat1, lon2, lat2) -> np.ndarray:
    """Initial great-circle bearing from point 1 to point 2, degrees clockwise from north
    (0 ≤ b < 360)."""
    p1, p2 = np.radians(lat1), np.radians(lat2)
    dl = np.radians(np.asarray(lon2) - np.asarray(lon1))
    y = np.sin(dl) * np.cos(p2)
    x = np.cos(p1) * np.sin(p2) - np.sin(p1) * np.cos(p2) * np.cos(dl)
    return np.degrees(np.arctan2(y, x)) % 360.0


def turn_deg(before: float, after: float) -> float:
    """Signed turn from heading ``before`` to ``after``: (-180, 180], right positive."""
    d = (after - before) % 360.0
    return d - 360.0 if d > 180.0 else d


def modifier(turn: float) -> str:
    """OSRM's modifier of a signed turn."""
    a = abs(turn)
    if a < STRAIGHT_DEG:
        return "straight"
    if a >= UTURN_DEG:
        return "uturn"
    side = "right" if turn > 0 else "left"
    if a < SLIGHT_DEG:
        return f"slight {side}"
    return f"sharp {side}" if a >= SHARP_DEG else side


class _Ways:
    """Bearings, names and road classes of a region's edges (``rr``: its router). Scalar
    lookups, one per node of a route: plain Python on the arrays (no per-call numpy)."""

    def __init__(self, rr) -> None:
        self.rr = rr
        r = rr.region
        self.r = r
        self.highway_names = r.highway_names
        self.geom_ptr, self.lon, self.lat = r.geom_ptr, r.geom_lon, r.geom_lat
        self.out_ptr, self.edge_u, self.edge_v = r.node_out_ptr, r.edge_u, r.edge_v
        self.hw = r.edge_highway
        self.roundabout = r.edge_roundabout

    def _bearing(self, i: int, j: int) -> float:
        lon, lat = self.lon, self.lat
        return _bearing(float(lon[i]), float(lat[i]), float(lon[j]), float(lat[j]))

    def out_bearing(self, e: int) -> float:
        """Heading leaving the tail of edge ``e``."""
        i = int(self.geom_ptr[e])
        return self._bearing(i, i + 1)

    def in_bearing(self, e: int) -> float:
        """Heading arriving at the head of edge ``e``."""
        j = int(self.geom_ptr[e + 1]) - 1
        return self._bearing(j - 1, j)

    def label(self, e: int) -> tuple[str, str]:
        """(name, ref) of edge ``e``."""
        return self.r.edge_label(e)

    def highway(self, e: int) -> str:
        return self.highway_names[int(self.hw[e])]

    def out_edges(self, node: int) -> range:
        return range(int(self.out_ptr[node]), int(self.out_ptr[node + 1]))

    def in_edges(self, node: int) -> np.ndarray:
        return self.rr.edges_into(node)

    def ring(self, e: int) -> bool:
        return bool(self.roundabout[e])

    def turns_from(self, v: int) -> set[int]:
        """The road edges the turn graph lets a route on vertex ``v`` turn onto (its
        restrictions applied)."""
        g = self.rr.graph
        heads = g._indices[int(g._indptr[v]) : int(g._indptr[v + 1])]
        return set(self.r.edge_original[heads].tolist())

    def roads(self, node: int, prev: int, cur: int, allowed: set[int]) -> Crossing:
        """The roads at ``node`` for a route arriving on road edge ``prev`` and leaving on
        ``cur`` (``allowed``: the edges it may turn onto): each road once, a two-way road's
        edge out and edge in joined (the same neighbour, within a degree), its bearing
        the edge out's first segment or the edge in's last, reversed."""
        roads: list[list] = []  # [bearing, entry, edge out, edge in, neighbour]
        for e in self.out_edges(node):
            roads.append([self.out_bearing(e), e in allowed, e, None, int(self.edge_v[e])])
        for e in self.in_edges(node).tolist():
            b, nb = (self.in_bearing(e) + 180.0) % 360.0, int(self.edge_u[e])
            two_way = next((rd for rd in roads if rd[3] is None and rd[4] == nb
                            and abs(turn_deg(rd[0], b)) < 1.0), None)  # fmt: skip
            if two_way is None:
                roads.append([b, False, None, e, nb])
            else:
                two_way[3] = e
        roads.sort(key=lambda rd: _deg(rd[0]))  # as written: 359.6° is 0
        return Crossing(0.0, node, [_deg(rd[0]) for rd in roads], [rd[1] for rd in roads],
                        next(k for k, rd in enumerate(roads) if rd[3] == prev),
                        next(k for k, rd in enumerate(roads) if rd[2] == cur))  # fmt: skip


def _bearing(lon1: float, lat1: float, lon2: float, lat2: float) -> float:
    """:func:`bearing_deg` of one pair of points, with :mod:`math`."""
    p1, p2, dl = math.radians(lat1), math.radians(lat2), math.radians(lon2 - lon1)
    y = math.sin(dl) * math.cos(p2)
    x = math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl)
    return math.degrees(math.atan2(y, x)) % 360.0


def maneuvers(rr, ev: EvaluatedRoute, coords: np.ndarray | None = None) -> list[Maneuver]:
    """The route's maneuvers: depart, those at its nodes, arrive (``rr``: its router;
    ``coords``: its polyline, if the caller has it)."""
    w = _Ways(rr)
    r = rr.region
    edges, road, starts, total_m = _route_nodes(r, ev)
    if coords is None:
        coords = np.asarray(rr.path_lonlat(edges, ev.start_offset_m, ev.end_offset_m))
    first_after = _segment_bearing(coords, 0)
    name, ref = w.label(road[0])
    out = [Maneuver(0.0, "depart", None, 0, round(first_after) % 360, name, ref)]
    i = 1
    while i < len(road):
        prev, cur = road[i - 1], road[i]
        node = int(r.edge_u[cur])
        before, after = w.in_bearing(prev), w.out_bearing(cur)
        turn = turn_deg(before, after)
        if w.ring(cur) and not w.ring(prev):  # entering a roundabout: one step, its exit
            j, exits = i, 0
            while j < len(road) and w.ring(road[j]):
                at = int(r.edge_v[road[j]])
                leaving = [e for e in w.out_edges(at) if not w.ring(e)]
                exits += bool(leaving)
                j += 1
            exit_edge = road[j] if j < len(road) else road[-1]
            name, ref = w.label(exit_edge)
            out_turn = turn_deg(before, w.out_bearing(exit_edge) if j < len(road) else after)
            m = Maneuver(float(starts[i]), "roundabout", modifier(out_turn), _deg(before),
                         _deg(after), name, ref, node, exit=max(exits, 1))  # fmt: skip
            _intersection(m, w.roads(node, prev, cur, w.turns_from(edges[i - 1])))
            out.append(m)
            i = j + 1
            continue
        m = _at_node(w, prev, cur, node, before, after, turn, float(starts[i]))
        if m is not None:
            _intersection(m, w.roads(node, prev, cur, w.turns_from(edges[i - 1])))
            out.append(m)
        i += 1
    last_before = _segment_bearing(coords, len(coords) - 2)
    name, ref = w.label(road[-1])
    out.append(Maneuver(total_m - _tail_cut(r, edges, ev), "arrive", None,
                        round(last_before) % 360, 0, name, ref))  # fmt: skip
    return _collapse(out)


def _collapse(ms: list[Maneuver]) -> list[Maneuver]:
    """Without the ``new name`` maneuvers that say nothing: a name lost (an unnamed
    bridge on a numbered road) or back to the one the driver is on, a road number
    unchanged."""
    ms = [m for k, m in enumerate(ms) if not _brief_name(ms, k)]
    kept = [ms[0]]
    name, ref = ms[0].name, ms[0].ref
    for m in ms[1:]:
        if m.type == "new name":
            if not (m.name and m.name != name) and not (not m.name and m.ref and m.ref != ref):
                ref = m.ref or ref
                continue
        kept.append(m)
        name, ref = m.name, m.ref
    return kept


def _brief_name(ms: list[Maneuver], k: int) -> bool:
    """Whether maneuver ``k`` is a new name held for under :data:`BRIEF_NAME_M` before a
    new name back to the one before it (a named bridge on a street)."""
    if not 0 < k < len(ms) - 1 or ms[k].type != "new name" or ms[k + 1].type != "new name":
        return False
    back = (ms[k + 1].name, ms[k + 1].ref) == (ms[k - 1].name, ms[k - 1].ref)
    return back and ms[k + 1].x_m - ms[k].x_m < BRIEF_NAME_M


def _tail_cut(r, edges: list[int], ev: EvaluatedRoute) -> float:
    """What the last edge's end offset leaves undriven, m."""
    return float(r.edge_length_m[edges[-1]]) - ev.end_offset_m


def _deg(b: float) -> int:
    return round(b) % 360


def _segment_bearing(coords: np.ndarray, k: int) -> float:
    """Bearing of the first non-degenerate segment from vertex ``k`` on (or before it)."""
    n = len(coords)
    for a in list(range(max(k, 0), n - 1)) + list(range(min(k, n - 2), -1, -1)):
        if np.any(coords[a] != coords[a + 1]):
            return float(bearing_deg(coords[a, 0], coords[a, 1], coords[a + 1, 0],
                                     coords[a + 1, 1]))  # fmt: skip
    return 0.0


def _at_node(w: _Ways, prev, cur, node, before, after, turn, x_m) -> Maneuver | None:
    """The maneuver from road edge ``prev`` onto ``cur`` at ``node``, or None (obvious)."""
    name, ref = w.label(cur)
    same = bool(name or ref) and (name, ref) == w.label(prev)
    options = [e for e in w.out_edges(node)
               if (int(w.edge_v[e]) != int(w.edge_u[prev]) and not w.roundabout[e])
               or e == cur]  # fmt: skip
    turns = {e: turn_deg(before, w.out_bearing(e)) for e in options}
    others = {e: t for e, t in turns.items() if e != cur}
    hw_prev, hw_cur = w.highway(prev), w.highway(cur)
    mod = modifier(turn)

    def make(kind: str, modifier_: str | None = mod) -> Maneuver:
        return Maneuver(x_m, kind, modifier_, _deg(before), _deg(after), name, ref, node)

    if hw_prev.endswith("_link") and not hw_cur.endswith("_link") and abs(turn) < SLIGHT_DEG:
        joining = [e for e in w.in_edges(node).tolist() if e != prev]
        if joining:  # a slip road running into a road another way also feeds
            side = "slight right" if turn_deg(w.in_bearing(joining[0]), after) < 0 else \
                "slight left"  # fmt: skip
            return make("merge", side)
    if hw_cur.endswith("_link") and not hw_prev.endswith("_link") and others:
        kind = "on ramp" if hw_prev in _MINOR_FOR_RAMP else "off ramp"
        return make(kind)
    if not others:  # no choice here: only a change of name is worth saying
        if same or not (name or ref):
            return None
        if abs(turn) < OBVIOUS_DEG:
            return make("new name")
        return make("turn")
    straightest = min(turns, key=lambda e: abs(turns[e]))
    if straightest == cur and abs(turn) < OBVIOUS_DEG:
        ahead = [e for e, t in others.items() if abs(t) < FORK_DEG]
        if ahead and not same and all(w.label(e) != w.label(prev) for e in ahead):
            if turn > max(turns[e] for e in ahead):
                return make("fork", "slight right")
            if turn < min(turns[e] for e in ahead):
                return make("fork", "slight left")
            return make("fork", "straight")
        if same or not (name or ref):
            return None
        return make("new name")
    if all(abs(t) >= OBVIOUS_DEG for t in turns.values()) and len(turns) >= 2 and \
            abs(turn) >= SLIGHT_DEG and mod != "uturn":  # fmt: skip
        return make("end of road", "right" if turn > 0 else "left")
    return make("continue" if same else "turn")


_MINOR_FOR_RAMP = {"primary", "secondary", "tertiary", "residential", "unclassified",
                   "living_street", "service", "primary_link", "secondary_link"}  # fmt: skip
"""Roads a ``*_link`` leaving them climbs onto a bigger road from (``on ramp``); off a
motorway or trunk it is an ``off ramp``."""


def _intersection(m: Maneuver, c: Crossing) -> None:
    """The maneuver's intersection (OSRM's first of its step): the roads at its node."""
    m.bearings, m.entry, m.in_index, m.out_index = c.bearings, c.entry, c.in_index, c.out_index


def crossings(rr, ev: EvaluatedRoute) -> list[Crossing]:
    """Every junction the route passes (a node with three roads or more), in order; the
    origin and the destination are not passed."""
    w = _Ways(rr)
    r = rr.region
    edges, road, starts, _ = _route_nodes(r, ev)
    out = []
    for i in range(1, len(road)):
        node = int(r.edge_u[road[i]])
        if int(w.out_ptr[node + 1] - w.out_ptr[node]) + len(w.in_edges(node)) < 3:
            continue  # at most two edges: a bend or a one-way run, never a junction
        c = w.roads(node, road[i - 1], road[i], w.turns_from(edges[i - 1]))
        if len(c.bearings) >= 3:
            c.x_m = float(starts[i])
            out.append(c)
    return out


def _route_nodes(r, ev: EvaluatedRoute) -> tuple[list[int], list[int], np.ndarray, float]:
    """A route's turn-graph vertices, their road edges, the distance from the start to
    each edge's start (m; the first edge from the origin's offset: where each node is) and
    to the last edge's end."""
    edges = [int(e) for e in ev.edges]
    road = [int(e) for e in r.edge_original[np.asarray(edges, dtype=np.int64)]]
    lengths = r.edge_length_m[np.asarray(edges, dtype=np.int64)].astype(np.float64)
    lengths[0] -= ev.start_offset_m
    return edges, road, np.concatenate(([0.0], np.cumsum(lengths[:-1]))), float(lengths.sum())


def along_m(coords: np.ndarray) -> np.ndarray:
    """Great-circle distance along a lon/lat polyline to each of its vertices, m."""
    lon, lat = np.radians(coords[:, 0]), np.radians(coords[:, 1])
    h = (
        np.sin(np.diff(lat) / 2) ** 2
        + np.cos(lat[1:]) * np.cos(lat[:-1]) * np.sin(np.diff(lon) / 2) ** 2
    )
    return np.concatenate(([0.0], np.cumsum(2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(h)))))


@dataclass
class LegTrack:
    """A leg's polyline and its synthesized profiles, read along it: what the steps and the
    annotations both need, computed once per leg.

    ``x_m`` is each vertex's distance from the start, the polyline's great-circle length
    scaled to the edges' (the profiles' distance).
    """

    ev: EvaluatedRoute
    coords: np.ndarray
    x_m: np.ndarray
    cases: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]
    """Each signal case's weight and its (distance, time, ranking energy) samples, moving."""

    @classmethod
    def of(cls, rr, ev: EvaluatedRoute, vehicle: Vehicle) -> LegTrack:
        coords = np.asarray(rr.path_lonlat(ev.edges, ev.start_offset_m, ev.end_offset_m))
        s = along_m(coords)
        x_m = s / s[-1] * ev.distance_m if s[-1] > 0 else np.zeros_like(s)
        cases = []
        for weight, profile in ev.cases:
            x = profile.x_m - profile.x_m[0]
            t = profile.t_s - profile.t_s[0]
            energy = cumulative_energy_j(profile, vehicle) + vehicle.accessory_w * t
            # Where the vehicle stands (a stop's dwell), interp takes the last sample's time.
            x_up = np.maximum.accumulate(x)
            keep = np.concatenate((x_up[1:] > x_up[:-1], [True]))
            cases.append((weight, x_up[keep], t[keep], energy[keep]))
        return cls(ev, coords, x_m, cases)

    def along(self, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Time (s) and ranking energy (J) from the start to each distance ``x_m``,
        expected over the signal cases; the leg's end is the leg's own figures."""
        t_out, e_out = np.zeros_like(x_m, dtype=np.float64), np.zeros_like(x_m, dtype=np.float64)
        for weight, x, t, energy in self.cases:
            t_out += weight * np.interp(x_m, x, t)
            e_out += weight * np.interp(x_m, x, energy)
        t_out[-1], e_out[-1] = self.ev.ttt_s, self.ev.energy_j  # not an interpolation's
        return t_out, e_out


def route_steps(rr, ev: EvaluatedRoute, vehicle: Vehicle, track: LegTrack | None = None
                ) -> list[Step]:  # fmt: skip
    """The route's steps, each maneuver to the next (the last, ``arrive``, of length 0)."""
    track = LegTrack.of(rr, ev, vehicle) if track is None else track
    coords, x_vertex = track.coords, track.x_m
    ms = maneuvers(rr, ev, coords)
    total_m = ev.distance_m
    x = np.clip(np.array([m.x_m for m in ms]), 0.0, total_m)
    x[-1] = total_m
    t, e = track.along(x)
    # Each maneuver sits at a node: a vertex of the polyline (the nearest in distance).
    at = np.clip(np.searchsorted(x_vertex, x), 0, len(coords) - 1)
    lower = np.clip(at - 1, 0, len(coords) - 1)
    at = np.where(np.abs(x_vertex[lower] - x) < np.abs(x_vertex[at] - x), lower, at)
    at[0], at[-1] = 0, len(coords) - 1
    passed = crossings(rr, ev)
    cx = np.array([c.x_m for c in passed])
    # A step's crossings lie after its maneuver and before the next one (whose own
    # intersection a crossing at that node is).
    lo = np.searchsorted(cx, x + 1e-6, side="left")
    hi = np.searchsorted(cx, x - 1e-6, side="left")
    steps = []
    for k, m in enumerate(ms):
        if k + 1 < len(ms):
            geom = coords[at[k] : at[k + 1] + 1]
            d, dt, de = x[k + 1] - x[k], t[k + 1] - t[k], e[k + 1] - e[k]
            between = passed[lo[k] : hi[k + 1]]
        else:
            geom, d, dt, de, between = coords[[-1, -1]], 0.0, 0.0, 0.0, []
        if len(geom) < 2:
            geom = np.vstack((geom, geom))
        steps.append(Step(m, float(d), float(dt), float(de), geom, between))
    return steps


def annotations(rr, ev: EvaluatedRoute, vehicle: Vehicle, track: LegTrack | None = None
                ) -> dict[str, np.ndarray]:  # fmt: skip
    """Per segment of the route's full polyline: distance (m), duration (s), ranking
    energy (J) and speed (m/s), from the synthesized profiles; they sum to the leg's."""
    track = LegTrack.of(rr, ev, vehicle) if track is None else track
    x = track.x_m
    t, e = track.along(x)
    d, dt = np.diff(x), np.diff(t)
    speed = np.divide(d, dt, out=np.zeros_like(d), where=dt > 0)
    return {"distance_m": d, "duration_s": dt, "energy_j": np.diff(e), "speed_mps": speed}


def summary(rr, ev: EvaluatedRoute) -> str:
    """OSRM's leg summary: the names of the (at most) two longest named ways, in route
    order."""
    r = rr.region
    road = r.edge_original[np.asarray(ev.edges, dtype=np.int64)]
    length = r.edge_length_m[road].astype(np.float64)
    names = r.street_names(r.edge_name[road])
    refs = r.street_names(r.edge_ref[road])
    by: dict[str, float] = {}
    first: dict[str, int] = {}
    for i, (n, f, ln) in enumerate(zip(names, refs, length.tolist(), strict=True)):
        label = n or f
        if label:
            by[label] = by.get(label, 0.0) + ln
            first.setdefault(label, i)
    top = sorted(by, key=lambda k: -by[k])[:2]
    return ", ".join(sorted(top, key=lambda k: first[k]))

"""OSM turn restrictions (``type=restriction`` relations) in the edge-expanded graph.

A restriction names a from-way, a via (one node, or one or more ways) and a to-way.
Read as a manoeuvre it is a path of OSM nodes: the from-way's node next to the via,
the via node(s), the to-way's node next to the via. On the built graph that path is
a sequence of edges (:func:`edge_sequences`):

* two edges (every via-node restriction at a junction): one turn, removed
  (``no_*``), or every other turn out of the from-edge removed (``only_*``);
* three or more (via ways): no single turn can be removed without forbidding
  more than the manoeuvre, so the edges driven between the first and the last
  junction get *restricted copies* (OSRM and GraphHopper do the same: duplicated
  via nodes or artificial via edges). Turning from the from-edge onto the first via
  edge leads onto its copy; the copy's turns are the original's, leading onto the
  next copy along the via, and the last copy lacks the forbidden turn (or has only
  the required one). Every driven sequence of edges is then one path of the turn
  graph, and the forbidden ones none (:func:`apply_restrictions`, an automaton over
  the restricted sequences, so overlapping restrictions compose).

A copy is an edge like any other for the weights and the search (same length,
speed, grade, end stop; turns of its own); ``edge_original`` maps it back to its
road edge, and only road edges are snapped to, listed or drawn.

Which restrictions bind a car: ``restriction:motorcar``, else
``restriction:motor_vehicle``, else ``restriction`` unless ``except`` names
``motorcar``, ``motor_vehicle`` or ``vehicle``. ``restriction:conditional`` is not
interpreted (a relation with only that key is skipped); time-limited ones in the
older ``day_on``/``hour_on``/``time`` tags are applied at all times.
"""

from __future__ import annotations

import collections
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.graph.osm import OsmData

EXEMPT_VALUES = frozenset({"motorcar", "motor_vehicle", "vehicle"})
"""``except=*`` values that exempt a car from a restriction (OSM wiki, Relation:restriction)."""

SKIP_REASONS = {
    "exempt": "except=* exempts motor cars",
    "other_vehicles": "only restriction:<vehicle> keys for other vehicles",
    "conditional": "only restriction:conditional (not interpreted)",
    "unknown_value": "restriction value neither no_* nor only_*",
    "invalid_members": "not one via and at least one from and to (one each for only_*)",
    "outside_extract": "a member way is not in the extract",
    "not_drivable": "a member way is not a drivable road",
    "not_at_via": "a from/to way does not start or end at the via",
    "via_not_connected": "the via ways do not join the from-way to the to-way",
    "not_in_graph": "the manoeuvre is not drivable in the graph (one-way against it, "
    "or outside the largest strongly connected component)",
    "no_junction": "the manoeuvre passes no junction of the graph",
}
"""Why a restriction is not applied (the keys of ``meta["turn_restrictions"]["skipped"]``)."""


@dataclass(frozen=True)
class Restriction:
    """A restriction that binds a car, as manoeuvres of OSM nodes.

    ``paths`` holds one node path per from-way × to-way pair: the from-way's node next
    to the via, the via node(s) in driving order, the to-way's node next to the via.
    """

    osm_id: int
    value: str
    paths: tuple[tuple[int, ...], ...]

    @property
    def only(self) -> bool:
        return self.value.startswith("only_")


def restriction_value(tags: dict[str, str]) -> tuple[str | None, str | None]:
    """The restriction that binds a car (``no_*``/``only_*``), or None and the skip reason."""
    for key in ("restriction:motorcar", "restriction:motor_vehicle"):
        if key in tags:
            value = tags[key]
            break
    else:
        value = tags.get("restriction")
        if value is None:
            conditional = any(k.endswith(":conditional") for k in tags)
            return None, "conditional" if conditional else "other_vehicles"
        exempt = {v.strip().lower() for v in tags.get("except", "").split(";")}
        if exempt & EXEMPT_VALUES:
            return None, "exempt"
    value = value.strip().lower()
    if not value.startswith(("no_", "only_")):
        return None, "unknown_value"
    return value, None


def _next_to(refs: Sequence[int], node: int) -> list[int]:
    """The way's node next to ``node`` where the way starts or ends there."""
    out = []
    if refs[-1] == node:
        out.append(refs[-2])
    if refs[0] == node:
        out.append(refs[1])
    return out


def _via_chains(data: OsmData, start: int, via_ways: list[int]) -> list[list[int]]:
    """Node paths along ``via_ways`` (in any member order) starting at node ``start``."""
    chains = []

    def extend(node: int, path: list[int], left: list[int]) -> None:
        if not left:
            chains.append(path)
            return
        for w in left:
            refs = list(data.ways[w][0])
            rest = [x for x in left if x != w]
            if refs[0] == node:
                extend(refs[-1], path + refs[1:], rest)
            if refs[-1] == node and refs[0] != refs[-1]:
                extend(refs[0], path + refs[-2::-1], rest)

    extend(start, [start], list(via_ways))
    return chains


def parse_restrictions(data: OsmData) -> tuple[list[Restriction], collections.Counter]:
    """The restrictions of ``data`` that bind a car, and the count of the others by reason."""
    out: list[Restriction] = []
    skipped: collections.Counter = collections.Counter()
    for rid, tags, members in data.restrictions:
        value, reason = restriction_value(tags)
        if value is None:
            skipped[reason] += 1
            continue
        paths, reason = _member_paths(data, value, members)
        if reason:
            skipped[reason] += 1
            continue
        out.append(Restriction(rid, value, tuple(paths)))
    return out, skipped


def _member_paths(data: OsmData, value: str, members) -> tuple[list[tuple[int, ...]], str | None]:
    frm = [ref for t, ref, role in members if t == "w" and role == "from"]
    to = [ref for t, ref, role in members if t == "w" and role == "to"]
    via_n = [ref for t, ref, role in members if t == "n" and role == "via"]
    via_w = [ref for t, ref, role in members if t == "w" and role == "via"]
    one_via = (len(via_n) == 1 and not via_w) or (not via_n and via_w)
    if not frm or not to or not one_via or (value.startswith("only_") and len(frm) + len(to) > 2):
        return [], "invalid_members"
    ways = frm + to + via_w
    if any(w not in data.ways for w in ways):
        return [], "not_drivable" if all(w in data.way_ids for w in ways) else "outside_extract"
    paths: list[tuple[int, ...]] = []
    at_via = True
    for f in frm:
        f_refs = data.ways[f][0]
        for t in to:
            t_refs = data.ways[t][0]
            if via_n:
                before, after = _next_to(f_refs, via_n[0]), _next_to(t_refs, via_n[0])
                at_via &= bool(before) and bool(after)
                ends = [(p, q) for p in before for q in after]
                if value.endswith("_u_turn") and f == t:  # back along a way closed at the via
                    ends = [(p, q) for p, q in ends if p == q]
                paths += [(p, via_n[0], q) for p, q in ends]
                continue
            for a in {f_refs[0], f_refs[-1]}:
                for chain in _via_chains(data, a, via_w):
                    ends = itertools.product(_next_to(f_refs, a), _next_to(t_refs, chain[-1]))
                    paths += [(p, *chain, q) for p, q in ends]
    if via_n and not at_via:
        return [], "not_at_via"
    if not paths:
        return [], "via_not_connected"
    return paths, None


def edge_sequences(
    path: tuple[int, ...],
    seg_edges: dict[tuple[int, int], list[int]],
    edge_nodes: Sequence[list[int]],
) -> list[tuple[int, ...]]:
    """The graph edges that drive the OSM node ``path``, in order (one tuple per way of
    driving it: parallel edges give several). ``seg_edges`` maps each segment (a, b) of
    the unsimplified graph to the edges containing it, ``edge_nodes`` lists each edge's
    OSM nodes."""
    found: list[tuple[int, ...]] = []

    def walk(seq: tuple[int, ...], k: int, j: int) -> None:
        # Node path[j] is node k of the last edge of seq.
        if j == len(path) - 1:
            found.append(seq)
            return
        nodes = edge_nodes[seq[-1]]
        if k < len(nodes) - 1:
            if nodes[k + 1] == path[j + 1]:
                walk(seq, k + 1, j + 1)
            return
        for f in seg_edges.get((path[j], path[j + 1]), ()):
            if edge_nodes[f][0] == path[j]:
                walk((*seq, f), 1, j + 1)

    for e in seg_edges.get((path[0], path[1]), ()):
        nodes = edge_nodes[e]
        for k in range(len(nodes) - 1):
            if nodes[k] == path[0] and nodes[k + 1] == path[1]:
                walk((e,), k + 1, 1)
    return found


def restricted_sequences(
    restrictions: list[Restriction],
    seg_edges: dict[tuple[int, int], list[int]],
    edge_nodes: Sequence[list[int]],
) -> tuple[set[tuple[int, ...]], dict[tuple[int, ...], set[int]], dict, list[int]]:
    """Forbidden edge sequences, required continuations and counts.

    Returns ``(forbidden, only, counts, applied_ids)``: ``forbidden`` holds the edge
    sequences of ``no_*`` manoeuvres; ``only`` maps the edges of an ``only_*``
    manoeuvre before its last to the allowed last edges; ``counts`` is
    ``{"applied": n, "skipped": {reason: n}}`` and ``applied_ids`` the OSM ids applied.
    """
    forbidden: set[tuple[int, ...]] = set()
    only: dict[tuple[int, ...], set[int]] = collections.defaultdict(set)
    skipped: collections.Counter = collections.Counter()
    applied: list[int] = []
    for r in restrictions:
        seqs = [s for p in r.paths for s in edge_sequences(p, seg_edges, edge_nodes)]
        if not seqs:
            skipped["not_in_graph"] += 1
            continue
        seqs = [s for s in seqs if len(s) >= 2]
        if not seqs:
            skipped["no_junction"] += 1
            continue
        for s in seqs:
            if r.only:
                only[s[:-1]].add(s[-1])
            else:
                forbidden.add(s)
        applied.append(r.osm_id)
    return forbidden, dict(only), {"applied": len(applied), "skipped": dict(skipped)}, applied


def apply_restrictions(
    arrays: dict[str, np.ndarray],
    forbidden: set[tuple[int, ...]],
    only: dict[tuple[int, ...], set[int]],
) -> dict[str, int]:
    """Remove the restricted turns from ``arrays`` and add the restricted copies (in place).

    The vertices of the turn graph become the states of an automaton reading the driven
    edges: a state is the longest suffix of the edges driven so far that begins a
    restricted sequence, its vertex the original edge when that suffix is one edge long,
    else a copy of its last edge. A turn is dropped when the sequence it completes ends
    in a forbidden one, or when the state ends in an ``only`` prefix whose allowed edges
    do not include it. Every per-edge array (``edge_*``) and the grade-profile and
    geometry CSRs are extended for the copies; ``edge_original`` maps every edge to its
    road edge; turns stay sorted by their from-edge.
    """
    E = len(arrays["edge_u"])
    t_from, t_to = arrays["turn_from_edge"], arrays["turn_to_edge"]
    prefixes = {s[:i] for s in forbidden for i in range(2, len(s))}
    prefixes |= {s[:i] for s in only for i in range(2, len(s) + 1)}
    starts = {s[0] for s in (*forbidden, *only, *prefixes)}
    t_ptr = np.searchsorted(t_from, np.arange(E + 1))

    def suffixes(seq: tuple[int, ...]):
        return (seq[i:] for i in range(len(seq)))

    copies: dict[tuple[int, ...], int] = {}
    queue = collections.deque((e,) for e in sorted(starts))
    new_turns: list[tuple[int, int, int]] = []  # (from vertex, to vertex, original turn)
    removed = 0
    while queue:
        state = queue.popleft()
        vertex = state[0] if len(state) == 1 else copies[state]
        allowed = [only[s] for s in suffixes(state) if s in only]
        for t in range(t_ptr[state[-1]], t_ptr[state[-1] + 1]):
            y = int(t_to[t])
            seq = (*state, y)
            if any(s in forbidden for s in suffixes(seq)) or any(y not in a for a in allowed):
                removed += len(state) == 1
                continue
            nxt = next((s for s in suffixes(seq) if len(s) >= 2 and s in prefixes), (y,))
            if len(nxt) >= 2 and nxt not in copies:
                copies[nxt] = E + len(copies)
                queue.append(nxt)
            new_turns.append((vertex, y if len(nxt) == 1 else copies[nxt], t))

    keep = np.flatnonzero(~np.isin(t_from, np.fromiter(starts, dtype=np.int64)))
    gen = np.array(new_turns, dtype=np.int64).reshape(-1, 3)
    frm = np.concatenate([t_from[keep], gen[:, 0]])
    to = np.concatenate([t_to[keep], gen[:, 1]])
    src = np.concatenate([keep, gen[:, 2]])
    order = np.lexsort((to, frm))
    angle, uturn = arrays["turn_angle_deg"][src[order]], arrays["turn_uturn"][src[order]]
    arrays["turn_from_edge"] = frm[order].astype(np.int32)
    arrays["turn_to_edge"] = to[order].astype(np.int32)
    arrays["turn_angle_deg"] = angle
    arrays["turn_uturn"] = uturn

    of = np.array([s[-1] for s in sorted(copies, key=copies.get)], dtype=np.int64)
    arrays["edge_original"] = np.concatenate([np.arange(E), of]).astype(np.int32)
    for name in [n for n in arrays if n.startswith("edge_") and n != "edge_original"]:
        arrays[name] = np.concatenate([arrays[name], arrays[name][of]])
    for ptr, values in (("gp_ptr", ("gp_offset_m", "gp_grade")),
                        ("geom_ptr", ("geom_lon", "geom_lat"))):  # fmt: skip
        p = arrays[ptr]
        lo, n = p[of], p[of + 1] - p[of]
        idx = np.repeat(lo - np.concatenate(([0], np.cumsum(n)[:-1])), n) + np.arange(n.sum())
        for name in values:
            arrays[name] = np.concatenate([arrays[name], arrays[name][idx]])
        arrays[ptr] = np.concatenate([p, p[-1] + np.cumsum(n)]).astype(p.dtype)
    return {"copies": len(copies), "turns_removed": removed}

"""Which approaches a stop binds: signs and signals as a driver meets them (docs/graph.md).

OSM puts a stop on a node; a driver meets it on one approach. The rules, in order:

* ``direction=forward|backward`` (or ``traffic_signals:direction``,
  ``stop:direction``, ``give_way:direction``): along or against the way's node order;
* ``direction=<degrees>`` or a cardinal point (``NE``, ``south``): the way the sign
  *faces* (OSM wiki, Key:direction), so it binds traffic heading the opposite way,
  within :data:`DIRECTION_TOLERANCE_DEG`;
* ``stop=all``: every approach;
* a stop or give-way sign on a junction node: the minor approaches (lower highway
  rank than the junction's best road; all where every road has the same rank);
* a stop or give-way sign on a way near exactly one junction (within
  :data:`NEAR_JUNCTION_M` along the road, none within that distance the other way):
  traffic driving towards that junction, not traffic leaving it (unless no approach
  drives towards it: a one-way road leaving the junction);
* else every approach.

Signals mapped per node (on each junction node of a dual carriageway, or on each
approach) are *clustered*: signal nodes within :data:`SIGNAL_CLUSTER_M` of each other
along the roads form one junction, whose nodes are the signals and every node on a
shortest road path between two of them (:func:`signal_clusters`). A signal binds
only a driver entering its cluster (arriving from a node outside it), so a passage
through the junction is one stop however many signal nodes it crosses. A signal tagged
with the approach it faces (a direction) is per-approach mapping already and joins no
cluster.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Mapping

SIGNAL_CLUSTER_M = 30.0
"""Signal nodes this close along the roads are one junction: per-approach signals of one
junction are mapped 8–29 m apart (Krems, Moscow: the next pairs are 33–47 m apart and
more often separate junctions)."""
NEAR_JUNCTION_M = 30.0
"""A sign this close to a junction (along the road) belongs to it (Krems stop signs stand
1–14 m before theirs)."""
DIRECTION_TOLERANCE_DEG = 60.0
"""A sign facing ``d`` binds traffic heading within this angle of ``d + 180°``."""

STOP_NONE, STOP_GIVE_WAY, STOP_SIGNAL, STOP_ROUNDABOUT, STOP_STOP = 0, 1, 2, 3, 4

_CARDINAL = {
    "n": 0.0, "nne": 22.5, "ne": 45.0, "ene": 67.5, "e": 90.0, "ese": 112.5, "se": 135.0,
    "sse": 157.5, "s": 180.0, "ssw": 202.5, "sw": 225.0, "wsw": 247.5, "w": 270.0,
    "wnw": 292.5, "nw": 315.0, "nnw": 337.5,
    "north": 0.0, "east": 90.0, "south": 180.0, "west": 270.0,
}  # fmt: skip
_DIRECTION_KEYS = {
    STOP_SIGNAL: ("traffic_signals:direction", "direction"),
    STOP_STOP: ("stop:direction", "direction"),
    STOP_GIVE_WAY: ("give_way:direction", "direction"),
}

# Importance rank of highway types: a stop/give-way sign on a junction node with no
# direction tag applies to the approaches of lower rank than the junction's best road.
_HWY_RANK = {
    "motorway": 10, "trunk": 9, "primary": 8, "secondary": 7, "tertiary": 6,
    "unclassified": 5, "residential": 4, "living_street": 3, "road": 4, "busway": 4,
}  # fmt: skip


def rank(highway: str) -> float:
    """Importance of a highway type (``*_link`` half a step below its road)."""
    base = highway.removesuffix("_link")
    return _HWY_RANK.get(base, 2) - (0.5 if highway.endswith("_link") else 0.0)


def parse_direction(tags: dict[str, str], code: int) -> str | float | None:
    """``"forward"``, ``"backward"``, ``"both"``, the bearing a sign faces (degrees), or None."""
    for key in _DIRECTION_KEYS.get(code, ("direction",)):
        value = (tags.get(key) or "").strip().lower()
        if not value:
            continue
        if value in ("forward", "backward"):
            return value
        if value in ("both", "all", "forward;backward", "backward;forward"):
            return "both"
        if value in _CARDINAL:
            return _CARDINAL[value]
        try:
            return float(value.removesuffix("°")) % 360.0
        except ValueError:
            return None  # unreadable: treated as untagged
    return None


def faces(facing_deg: float, heading_deg: float) -> bool:
    """Does a sign facing ``facing_deg`` bind traffic heading ``heading_deg``?"""
    off = (heading_deg - facing_deg - 180.0 + 180.0) % 360.0 - 180.0
    return abs(off) < DIRECTION_TOLERANCE_DEG


def stop_applies(
    tags: dict[str, str], code: int, *, forward: bool, heading_deg: float, approach_rank: float,
    rank_range: tuple[float, float], junction: bool, toward_junction: bool | None,
) -> bool:  # fmt: skip
    """Does the stop tagged on a node bind a driver arriving along this segment?

    ``forward``: the segment runs along its way's node order; ``heading_deg``: its
    bearing; ``junction``: the node joins more than two neighbours;
    ``toward_junction``: for a node on a way near exactly one junction, whether the
    segment drives towards it (None otherwise). Module docstring for the rules.
    """
    direction = parse_direction(tags, code)
    if direction == "forward":
        return forward
    if direction == "backward":
        return not forward
    if isinstance(direction, float):
        return faces(direction, heading_deg)
    if direction == "both" or tags.get("stop") == "all":
        return True
    if code in (STOP_STOP, STOP_GIVE_WAY) and junction:
        # A sign on the junction node itself binds the minor approaches; where every
        # road at the junction has the same rank there is no minor one, and it binds all.
        low, high = rank_range
        return approach_rank < high or low == high
    if toward_junction is not None:
        return toward_junction
    return True


Adjacency = Mapping[int, dict[int, float]]


def junction_ahead(adj: Adjacency, node: int, max_m: float = NEAR_JUNCTION_M) -> int | None:
    """For a node on a way (two neighbours): the neighbour towards the one junction
    within ``max_m`` along the road, or None (no junction that close, or one each way)."""
    if len(adj.get(node, ())) != 2:
        return None
    sides = []
    for first in adj[node]:
        prev, cur, dist = node, first, adj[node][first]
        while dist <= max_m and len(adj[cur]) == 2 and cur != node:
            nxt = next(x for x in adj[cur] if x != prev)
            prev, cur, dist = cur, nxt, dist + adj[cur][nxt]
        if dist <= max_m and len(adj[cur]) > 2:
            sides.append(first)
    return sides[0] if len(sides) == 1 else None


def _within(adj: Adjacency, source: int, max_m: float) -> dict[int, float]:
    """Road distance from ``source`` to every node within ``max_m`` (Dijkstra)."""
    dist = {source: 0.0}
    heap = [(0.0, source)]
    while heap:
        d, x = heapq.heappop(heap)
        if d > dist[x]:
            continue
        for y, length in adj.get(x, {}).items():
            nd = d + length
            if nd <= max_m and nd < dist.get(y, math.inf):
                dist[y] = nd
                heapq.heappush(heap, (nd, y))
    return dist


def signal_clusters(
    adj: Adjacency, signals: Iterable[int], max_m: float = SIGNAL_CLUSTER_M
) -> dict[int, frozenset[int]]:
    """The nodes of every signal's cluster (module docstring): the signals joined by road
    paths of at most ``max_m`` (transitively), and every node on a shortest such path."""
    signals = [s for s in signals if s in adj]
    dist = {s: _within(adj, s, max_m) for s in signals}
    parent = {s: s for s in signals}

    def root(s: int) -> int:
        while parent[s] != s:
            parent[s] = parent[parent[s]]
            s = parent[s]
        return s

    inner: dict[int, set[int]] = {s: {s} for s in signals}
    signal_set = set(signals)
    for s in signals:
        for t in sorted(signal_set.intersection(dist[s])):  # the signals within max_m only
            if t <= s:
                continue
            d = dist[s][t]
            on_path = {x for x, ds in dist[s].items() if ds + dist[t].get(x, math.inf) <= d + 1e-6}
            rs, rt = root(s), root(t)
            if rs != rt:
                parent[rt] = rs
                inner[rs] |= inner.pop(rt)
            inner[rs] |= on_path
    return {s: frozenset(inner[root(s)]) for s in signals}

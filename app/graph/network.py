"""The drivable network as segment arrays, and its simplification, by osmnx's rules.

osmnx builds a networkx node for every OSM node and an attribute dict for every segment
before it simplifies. On real roads (about four shape points per graph edge) that is
what a large build spends its memory and time on: a 10^6-edge mosaic of real extracts
held 19.6 GiB and had not finished after an hour (docs/big_region.md). The functions
here apply osmnx 2's own rules to numpy arrays instead, written by hand for that reason:

* :func:`segments_from_ways`: ``osmnx.graph._add_paths`` (consecutive duplicate nodes
  dropped, one-way and reversed ways, both directions otherwise, insertion order) and
  ``osmnx.distance.add_edge_lengths`` (its own ``great_circle``);
* :func:`simplify`: ``osmnx.simplification.simplify_graph``: the endpoints of
  ``_is_endpoint`` (self-loops, dead ends, anything but a two-neighbour node of degree 2
  or 4, kept nodes, differing edge attributes), one path per endpoint and successor
  through the other nodes, the first of parallel segments taken on each hop, and rings
  without an endpoint dropped (``remove_rings``).

tests/graph/test_network.py checks both against osmnx itself on real extracts.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from app.graph.osm import OsmData, all_refs

# osmnx.graph._add_paths: oneway values meaning True, and those that reverse the node order.
_ONEWAY_VALUES = frozenset({"yes", "true", "1", "-1", "reverse", "T", "F"})
_REVERSED_VALUES = frozenset({"-1", "reverse", "T"})


def way_is_oneway(tags: dict[str, str]) -> bool:
    """osmnx's ``_is_path_one_way`` for a driving network (not bidirectional)."""
    return tags.get("oneway") in _ONEWAY_VALUES or tags.get("junction") == "roundabout"


@dataclass
class Segments:
    """Directed segments between consecutive OSM nodes of the drivable ways, in the order
    osmnx adds them (way by way; a two-way way's reverse copies after its forward ones)."""

    node_osmid: np.ndarray
    """int64, sorted: every node of a drivable way (segment ends index into it)."""
    node_lon: np.ndarray
    node_lat: np.ndarray
    u: np.ndarray
    """int32 tail node index of each segment."""
    v: np.ndarray
    way: np.ndarray
    """int32 index into :attr:`way_osmid`."""
    forward: np.ndarray
    """bool: the segment drives along its way's node order."""
    length_m: np.ndarray
    way_osmid: np.ndarray
    """int64 way ids, in the order of ``OsmData.ways``."""
    way_oneway: np.ndarray

    @property
    def n_nodes(self) -> int:
        return len(self.node_osmid)

    def node_index(self, osmids) -> np.ndarray:
        """Indices of OSM node ids (all must be network nodes)."""
        return np.searchsorted(self.node_osmid, np.asarray(osmids, dtype=np.int64))


def great_circle_m(lat1, lon1, lat2, lon2) -> np.ndarray:
    """osmnx.distance.great_circle (the same float operations), NaN as 0 like its
    add_edge_lengths."""
    from osmnx.distance import great_circle

    d = np.asarray(great_circle(lat1, lon1, lat2, lon2), dtype=np.float64)
    d[np.isnan(d)] = 0.0
    return d


def segments_from_ways(data: OsmData) -> Segments:
    """The segments osmnx's ``graph_from_xml`` would build from ``data``'s ways."""
    wids = np.fromiter(data.ways.keys(), dtype=np.int64, count=len(data.ways))
    counts = np.fromiter((len(r) for r, _ in data.ways.values()), dtype=np.int64, count=len(wids))
    flat = all_refs(data)
    way_of = np.repeat(np.arange(len(wids), dtype=np.int64), counts)
    oneway = np.fromiter((way_is_oneway(t) for _, t in data.ways.values()), bool, len(wids))
    rev = oneway & np.fromiter(
        (t.get("oneway") in _REVERSED_VALUES for _, t in data.ways.values()), bool, len(wids)
    )
    del counts
    # osmnx._convert_path: consecutive duplicate nodes collapse to one.
    keep = np.ones(len(flat), dtype=bool)
    keep[1:] = (flat[1:] != flat[:-1]) | (way_of[1:] != way_of[:-1])
    flat, way_of = flat[keep], way_of[keep]
    del keep
    # A reversed one-way is driven against its node order.
    start = np.searchsorted(way_of, np.arange(len(wids)))
    pos = np.arange(len(flat)) - start[way_of]
    order = np.lexsort((np.where(rev[way_of], -pos, pos), way_of))
    flat, way_of = flat[order], way_of[order]
    del order, pos
    node_osmid = np.unique(flat)
    idx = np.searchsorted(node_osmid, flat).astype(np.int32)
    pair = np.flatnonzero(way_of[1:] == way_of[:-1])
    fu, fv, fw = idx[pair], idx[pair + 1], way_of[pair].astype(np.int32)
    del flat, idx, pair
    two = ~oneway[fw]
    # Insertion order: each way's forward segments, then its reverse copies.
    u = np.concatenate([fu, fv[two]])
    v = np.concatenate([fv, fu[two]])
    w = np.concatenate([fw, fw[two]])
    copy = np.concatenate([np.zeros(len(fu), np.int8), np.ones(int(two.sum()), np.int8)])
    order = np.lexsort((copy, w))  # stable: the segments' own order within each copy
    u, v, w, copy = u[order], v[order], w[order], copy[order]
    del fu, fv, fw, two, order
    forward = (copy == 0) & ~rev[w]
    lonlat = data.lonlat(node_osmid)
    seg = Segments(
        node_osmid=node_osmid, node_lon=lonlat[:, 0].copy(), node_lat=lonlat[:, 1].copy(),
        u=u, v=v, way=w, forward=forward, length_m=np.empty(0), way_osmid=wids,
        way_oneway=oneway,
    )  # fmt: skip
    _forward_on_repeating_ways(seg, data)
    seg.length_m = great_circle_m(
        seg.node_lat[u], seg.node_lon[u], seg.node_lat[v], seg.node_lon[v]
    )
    return seg


def _forward_on_repeating_ways(seg: Segments, data: OsmData) -> None:
    """A way that visits a node pair both ways (a -> b ... b -> a) has both directions
    among its own consecutive pairs: those segments count as forward too."""
    refs_of = list(data.ways.values())
    repeat = np.fromiter((len(set(r)) < len(r) for r, _ in refs_of), bool, len(refs_of))
    for s in np.flatnonzero(~seg.forward & repeat[seg.way]):
        refs = refs_of[seg.way[s]][0]
        a, b = int(seg.node_osmid[seg.u[s]]), int(seg.node_osmid[seg.v[s]])
        if any(p == a and q == b for p, q in itertools.pairwise(refs)):
            seg.forward[s] = True


@dataclass
class Simplified:
    """The simplified edges: each is a run of segments (one for an edge between two
    endpoints, the hops of a path otherwise)."""

    endpoint: np.ndarray
    """bool per node."""
    edge_ptr: np.ndarray
    edge_segs: np.ndarray
    """Segment indices of each edge, in driving order (CSR by :attr:`edge_ptr`)."""
    merged: np.ndarray
    """bool per edge: a path through non-endpoints (osmnx gives these a geometry)."""

    def __len__(self) -> int:
        return len(self.edge_ptr) - 1


def _endpoints(seg: Segments, keep: np.ndarray, differ: list[np.ndarray]) -> np.ndarray:
    """osmnx ``_is_endpoint`` for every node at once."""
    N, u, v = seg.n_nodes, seg.u.astype(np.int64), seg.v.astype(np.int64)
    end = np.zeros(N, dtype=bool)
    end[u[u == v]] = True  # rule 1: a self-loop
    indeg, outdeg = np.bincount(v, minlength=N), np.bincount(u, minlength=N)
    end |= (indeg == 0) | (outdeg == 0)  # rule 2
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    und = np.unique(lo[lo != hi] * N + hi[lo != hi])
    n_nb = np.bincount(und // N, minlength=N) + np.bincount(und % N, minlength=N)
    deg = indeg + outdeg
    end |= ~((n_nb == 2) & ((deg == 2) | (deg == 4)))  # rule 3
    end |= keep  # rule 4
    for codes in differ:  # rule 5: any attribute with two values on its edges
        mn = np.full(N, np.iinfo(np.int64).max)
        mx = np.full(N, np.iinfo(np.int64).min)
        c = codes.astype(np.int64)
        for ends in (u, v):
            np.minimum.at(mn, ends, c)
            np.maximum.at(mx, ends, c)
        end |= (mn != mx) & (mx >= mn)
    return end


def simplify(
    seg: Segments, keep: np.ndarray, differ: list[np.ndarray], node_order: np.ndarray
) -> Simplified:
    """osmnx's ``simplify_graph`` on ``seg``: ``keep`` marks nodes kept as endpoints
    (``node_attrs_include``), ``differ`` holds one integer code per segment for each
    attribute of ``edge_attrs_differ``. ``node_order`` lists the node indices in the order
    osmnx's graph holds them (the file's): it fixes the order osmnx finds the paths in,
    and so the keys of parallel edges."""
    N = seg.n_nodes
    end = _endpoints(seg, keep, differ)
    u, v = seg.u.astype(np.int64), seg.v.astype(np.int64)
    # Edges between two endpoints stay as they are, every parallel copy.
    direct = np.flatnonzero(end[u] & end[v])
    # Hops: distinct (tail, head) pairs, each driven on its first-added segment.
    keys, first = np.unique(u * N + v, return_index=True)
    del u, v  # (each array here is one per segment: freed once used, for the peak)
    hu, hv = keys // N, keys % N
    del keys
    out_ptr = np.searchsorted(hu, np.arange(N + 1))
    # The hop after a -> b through a non-endpoint b: b's other out-neighbour (it has two
    # neighbours, one of them a).
    k = out_ptr[hv + 1] - out_ptr[hv]
    o1 = np.minimum(out_ptr[hv], len(hu) - 1)
    o2 = np.minimum(o1 + 1, len(hu) - 1)
    nxt = np.where(hv[o1] != hu, o1, np.where(k == 2, o2, -1))
    nxt[(k == 0) | end[hv]] = -1
    del k, o1, o2, out_ptr
    # Paths start on each hop from an endpoint to a non-endpoint, in osmnx's order: its
    # endpoints as a Python set iterates them, then each one's successors as added.
    cur = np.flatnonzero(end[hu] & ~end[hv])
    ends_in_order = seg.node_osmid[node_order[end[node_order]]].tolist()
    as_set = np.fromiter(set(ends_in_order), np.int64, len(ends_in_order))  # osmids hash
    set_rank = np.zeros(N, dtype=np.int64)
    set_rank[seg.node_index(as_set)] = np.arange(len(as_set))
    cur = cur[np.lexsort((first[cur], set_rank[hu[cur]]))]
    # Walk every path one hop per step, all at once.
    chain = np.arange(len(cur))
    steps_c, steps_h, step = [chain], [cur], 0
    active = ~end[hv[cur]]
    while active.any() and step <= len(hu):
        step += 1
        chain, cur = chain[active], nxt[cur[active]]
        ok = cur >= 0  # -1: osmnx's "unexpected simplify pattern": the path stops there
        chain, cur = chain[ok], cur[ok]
        steps_c.append(chain)
        steps_h.append(cur)
        active = ~end[hv[cur]]
    n_paths = len(steps_c[0])
    c_all, h_all = np.concatenate(steps_c), np.concatenate(steps_h)
    del steps_c, steps_h, chain, cur, nxt
    order = np.argsort(c_all, kind="stable")  # steps were appended in order
    path_segs = first[h_all[order]]
    del order, h_all
    path_len = np.bincount(c_all, minlength=n_paths)
    edge_segs = np.concatenate([direct, path_segs]).astype(np.int64)
    lens = np.concatenate([np.ones(len(direct), np.int64), path_len])
    merged = np.concatenate([np.zeros(len(direct), bool), np.ones(n_paths, bool)])
    edge_ptr = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
    return Simplified(endpoint=end, edge_ptr=edge_ptr, edge_segs=edge_segs, merged=merged)


class Adjacency(Mapping):
    """Undirected neighbours of every node with the segment length, m (the shorter one of
    parallel segments), as app.graph.stops reads them (``adj[node][neighbour]``). Held as
    CSR arrays and read one node at a time: a dict of dicts per OSM node would be millions
    of them on a large region."""

    def __init__(self, seg: Segments, mask: np.ndarray | None = None):
        N = seg.n_nodes
        u, v, length = seg.u.astype(np.int64), seg.v.astype(np.int64), seg.length_m
        if mask is not None:
            u, v, length = u[mask], v[mask], length[mask]
        a, b = np.concatenate([u, v]), np.concatenate([v, u])
        ln = np.concatenate([length, length])
        order = np.lexsort((ln, b, a))  # shortest first among parallels
        a, b, ln = a[order], b[order], ln[order]
        first = np.ones(len(a), dtype=bool)
        first[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
        self._nb, self._len = b[first], ln[first]
        self._ptr = np.searchsorted(a[first], np.arange(N + 1))
        self._osmid = seg.node_osmid

    def _i(self, node: int) -> int:
        i = int(np.searchsorted(self._osmid, node))
        if i >= len(self._osmid) or self._osmid[i] != node or self._ptr[i] == self._ptr[i + 1]:
            raise KeyError(node)
        return i

    def __getitem__(self, node: int) -> dict[int, float]:
        i = self._i(node)
        lo, hi = self._ptr[i], self._ptr[i + 1]
        nb = self._osmid[self._nb[lo:hi]].tolist()
        return dict(zip(nb, self._len[lo:hi].tolist(), strict=True))

    def __contains__(self, node: object) -> bool:
        try:
            self._i(node)  # type: ignore[arg-type]
        except KeyError:
            return False
        return True

    def __iter__(self):
        has = np.flatnonzero(np.diff(self._ptr) > 0)
        return iter(self._osmid[has].tolist())

    def __len__(self) -> int:
        return int(np.count_nonzero(np.diff(self._ptr) > 0))


def codes(values) -> np.ndarray:
    """Integer codes of hashable values (None its own), for :func:`simplify`'s ``differ``."""
    index: dict = {}
    return np.fromiter((index.setdefault(x, len(index)) for x in values), dtype=np.int64)

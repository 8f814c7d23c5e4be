"""A region's places and paths: snapping, OSM ids and edge keys, geometry, end offsets.

:class:`RegionLookup` is the part of :class:`~app.routing.router.RegionRouter` that knows
where things are and nothing of energy: the planner adds evaluation
(:mod:`app.routing.evaluation`) and the search on top.
"""

from __future__ import annotations

import functools

import numpy as np

from app.graph.region import RegionGraph
from app.routing.snap import (
    MAX_SNAP_M,
    Snap,
    build_segment_index,
    edge_coords_between,
    snap,
)


class OffsetError(ValueError):
    """An end offset off its edge (``field`` names it: ``start_offset_m``, ``end_offset_m``)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class RegionLookup:
    """Snapping index and path lookups of one region (``region``: its arrays as plain
    ndarrays, set by the router)."""

    region: RegionGraph

    def _init_lookup(self) -> None:
        self.index = build_segment_index(self.region)
        self.piece_ptr = np.searchsorted(self.index.edge, np.arange(self.region.n_edges + 1))
        self.bbox = self.region.bbox  # a reduction over all geometry: once, not per request

    @functools.cached_property
    def _into(self) -> tuple[np.ndarray, np.ndarray]:
        """Road edges by head node (CSR: order, pointers), on first use: only turn-by-turn
        guidance asks, so a server that never gives steps never sorts its 10^6 edges."""
        v = np.asarray(self.region.edge_v[: self.region.n_road_edges])
        order = np.argsort(v, kind="stable").astype(np.int32)
        return order, np.searchsorted(v[order], np.arange(self.region.n_nodes + 1))

    def edges_into(self, node: int) -> np.ndarray:
        """The road edges ending at ``node`` (the turn-by-turn guidance's merges)."""
        order, ptr = self._into
        return order[ptr[node] : ptr[node + 1]]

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

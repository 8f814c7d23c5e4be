"""Snapping coordinates to the nearest drivable edge (not just the nearest node).

Where a route may start or end (the end-offset rule, docs/routing.md §Snapping): the
nearest point of the network is found; if it lies within :data:`NODE_TOL_M` of a node
along its edge, the point *is* that node, and a route leaving it starts on any edge out
of the node (at offset 0), a route arriving ends on any edge into it (at its full
length). Otherwise the point lies inside its edge and a route starts or ends there, on
that edge or on the reverse edge of a two-way road. So an end edge is never driven for
zero length: a route does not turn onto (or off) an edge at the node it ends (starts) at,
which would make a copy of the same path with a turn and perhaps a stop charged at the
end node.

The projection is a local equirectangular one around the query point: over
the few hundred metres that matter for a snap its error is far below GPS
noise, and it keeps the search a handful of vectorized numpy operations over
every geometry segment of the region (osmnx's ``nearest_edges`` needs a
projected GeoDataFrame and an R-tree, which cost more to build per region
than this whole scan costs per query).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.graph.region import RegionGraph

EARTH_RADIUS_M = 6_371_008.8
MAX_SNAP_M = 500.0
"""Default snapping limit: a point farther than this from every drivable edge is refused."""
TWIN_TOL_M = 1.0
"""Edges within this distance of the best one are offered too (the reverse direction of a
two-way street shares its geometry), so the search can pick the direction."""
NODE_TOL_M = 1.0
"""A snapped point this close to a node along its edge is taken to be at the node (as
close as the twins: an edge through the node is then within :data:`TWIN_TOL_M` too)."""


@dataclass(frozen=True)
class SegmentIndex:
    """Every straight piece of every road edge's geometry, with offsets in m.

    A piece is two consecutive points of the region's (memory-mapped) geometry arrays; only
    what the geometry does not hold is kept here, in a few arrays per piece (a region of
    10^6 edges has ~4 x 10^6 pieces: its boxes and end points as arrays of their own were
    ~0.3 GiB of every worker's private memory).
    """

    edge: np.ndarray  # edge index of each piece (int32)
    start: np.ndarray  # index of each piece's first point in geom_lon / geom_lat
    offset_m: np.ndarray  # distance along the edge at the piece start (scaled to edge length)
    length_m: np.ndarray  # piece length (scaled to edge length)
    geom_lon: np.ndarray  # the region's geometry points
    geom_lat: np.ndarray
    # The graph around the pieces, for points that snap onto a node.
    edge_u: np.ndarray
    edge_v: np.ndarray
    edge_length_m: np.ndarray
    out_ptr: np.ndarray  # road edges out of node n: out_ptr[n] : out_ptr[n + 1] (sorted by u)
    in_ptr: np.ndarray  # road edges into node n: in_edge[in_ptr[n] : in_ptr[n + 1]]
    in_edge: np.ndarray
    node_lon: np.ndarray
    node_lat: np.ndarray
    # A grid of CELL_DEG cells over the pieces' south-west corners, for the pre-filter
    # (testing every piece's box took most of a snap at 10^6 edges; a window of longitude
    # still held ~10^5 pieces). Pieces larger than a cell either way (long straight roads)
    # are few and always tested.
    grid_lon0: float  # the grid's south-west corner
    grid_lat0: float
    grid_nx: int  # cells west to east
    grid_ny: int  # cells south to north
    cell_ptr: np.ndarray  # CSR over cells (cx * grid_ny + cy) into cell_pieces
    cell_pieces: np.ndarray  # the small pieces' indices, cell by cell, ascending in each
    wide: np.ndarray  # the large pieces' indices

    def ends(self, pieces: np.ndarray) -> tuple[np.ndarray, ...]:
        """(lon0, lat0, lon1, lat1) of ``pieces``: their first and last point."""
        i0 = self.start[pieces]
        lon, lat = self.geom_lon, self.geom_lat
        return lon[i0], lat[i0], lon[i0 + 1], lat[i0 + 1]

    def near_boxes(self, lon0: float, lon1: float, lat0: float, lat1: float) -> np.ndarray:
        """Indices (ascending) of the pieces whose box meets [lon0, lon1] x [lat0, lat1]."""
        # A small piece that meets the window has its south-west corner at most a cell
        # west and south of it: the cells from there to the window's north-east corner.
        cx0, cy0 = self._cell(lon0 - CELL_DEG, lat0 - CELL_DEG)
        cx1, cy1 = self._cell(lon1, lat1)
        parts = [self.wide]
        if cx0 <= cx1 and cy0 <= cy1:
            rows = np.arange(cx0, cx1 + 1) * self.grid_ny
            lo, hi = self.cell_ptr[rows + cy0], self.cell_ptr[rows + cy1 + 1]
            parts += [self.cell_pieces[a:b] for a, b in zip(lo.tolist(), hi.tolist(), strict=True)]
        cand = np.concatenate(parts)
        a_lon, a_lat, b_lon, b_lat = self.ends(cand)
        hit = (
            (np.maximum(a_lon, b_lon) >= lon0) & (np.minimum(a_lon, b_lon) <= lon1)
            & (np.maximum(a_lat, b_lat) >= lat0) & (np.minimum(a_lat, b_lat) <= lat1)
        )  # fmt: skip
        return np.sort(cand[hit])

    def _cell(self, lon: float, lat: float) -> tuple[int, int]:
        """The cell of a point, clipped to the grid (a point outside it: the edge cell)."""
        cx = int(np.clip(np.floor((lon - self.grid_lon0) / CELL_DEG), 0, self.grid_nx - 1))
        cy = int(np.clip(np.floor((lat - self.grid_lat0) / CELL_DEG), 0, self.grid_ny - 1))
        return cx, cy


CELL_DEG = 0.01
"""Grid cell of the snap's pre-filter, degrees (~1.1 km north-south; a snap's window of
2 x 501 m meets 4-9 cells). Pieces larger than a cell either way are tested on every snap."""


def _haversine_m(lon0, lat0, lon1, lat1):
    p0, p1 = np.radians(lat0), np.radians(lat1)
    dphi = p1 - p0
    dlmb = np.radians(lon1 - lon0)
    h = np.sin(dphi / 2) ** 2 + np.cos(p0) * np.cos(p1) * np.sin(dlmb / 2) ** 2
    return 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.minimum(h, 1.0)))


def build_segment_index(region: RegionGraph) -> SegmentIndex:
    """Index the geometry pieces of ``region``'s road edges (once per region; a point
    snaps onto a road edge, never onto a restricted copy of one)."""
    ptr = region.geom_ptr[: region.n_road_edges + 1]
    n_pts = int(ptr[-1])
    starts = np.ones(n_pts, dtype=bool)
    starts[ptr[1:] - 1] = False  # an edge's last point starts no piece
    i0 = np.flatnonzero(starts[: n_pts - 1]) if n_pts > 1 else np.empty(0, dtype=np.int64)
    edge = np.searchsorted(ptr, i0, side="right") - 1
    lon, lat = region.geom_lon, region.geom_lat
    raw = _haversine_m(lon[i0], lat[i0], lon[i0 + 1], lat[i0 + 1])
    total = np.bincount(edge, weights=raw, minlength=region.n_edges)
    # Scale the pieces so they sum to the edge's own length (osmnx's great-circle sum).
    scale = np.divide(region.edge_length_m, total, out=np.ones_like(total), where=total > 0)[edge]
    length = raw * scale
    cum = np.cumsum(length)
    first_of_edge = np.r_[True, edge[1:] != edge[:-1]]
    base = np.maximum.accumulate(np.where(first_of_edge, cum - length, 0.0))
    offset = cum - length - base
    # Road edges into each node (node_out_ptr already holds road edges only, by tail).
    road_v = np.asarray(region.edge_v[: region.n_road_edges])
    in_edge = np.argsort(road_v, kind="stable")
    in_ptr = np.searchsorted(road_v[in_edge], np.arange(region.n_nodes + 1))
    min_lon, min_lat = np.minimum(lon[i0], lon[i0 + 1]), np.minimum(lat[i0], lat[i0 + 1])
    wide = ((np.maximum(lon[i0], lon[i0 + 1]) - min_lon > CELL_DEG)
            | (np.maximum(lat[i0], lat[i0 + 1]) - min_lat > CELL_DEG))  # fmt: skip
    small = np.flatnonzero(~wide)
    g_lon0 = float(min_lon.min()) if min_lon.size else 0.0
    g_lat0 = float(min_lat.min()) if min_lat.size else 0.0
    cx = np.floor((min_lon[small] - g_lon0) / CELL_DEG).astype(np.int64)
    cy = np.floor((min_lat[small] - g_lat0) / CELL_DEG).astype(np.int64)
    nx, ny = int(cx.max(initial=0)) + 1, int(cy.max(initial=0)) + 1
    cell = cx * ny + cy
    by_cell = np.argsort(cell, kind="stable")  # ascending piece index within a cell
    cell_ptr = np.searchsorted(cell[by_cell], np.arange(nx * ny + 1))
    del cx, cy, min_lon, min_lat
    small_int = np.int32 if n_pts < np.iinfo(np.int32).max else np.int64
    return SegmentIndex(
        edge.astype(np.int32), i0.astype(small_int), offset, length, lon, lat,
        np.asarray(region.edge_u), np.asarray(region.edge_v), np.asarray(region.edge_length_m),
        np.asarray(region.node_out_ptr), in_ptr, in_edge,
        np.asarray(region.node_lon), np.asarray(region.node_lat),
        g_lon0, g_lat0, nx, ny, cell_ptr, small[by_cell].astype(small_int),
        np.flatnonzero(wide).astype(small_int),
    )  # fmt: skip


@dataclass(frozen=True)
class Snap:
    """Where a coordinate joins the network.

    Attributes
    ----------
    edges
        The edges through the snapped point, the one it was found on first: inside an
        edge, that edge and its reverse twin if any; at a node, every edge out of it and
        every edge into it.
    offsets_m
        Distance from each edge's start to the snapped point, m (at a node: 0 on the
        edges out of it, their length on the edges into it).
    distance_m
        Distance from the query point to the snapped point, m.
    lon, lat
        The snapped point.
    node
        The node (region index) the point is at, or None inside an edge.
    start_edges, start_offsets_m
        Where a route leaving the point starts: the edges of ``edges`` it drives on from
        the point (all of them inside an edge, the edges out of a node).
    end_edges, end_offsets_m
        Where a route arriving ends: the edges it drives into the point on.
    """

    edges: tuple[int, ...]
    offsets_m: tuple[float, ...]
    distance_m: float
    lon: float
    lat: float
    node: int | None = None
    start_edges: tuple[int, ...] = ()
    start_offsets_m: tuple[float, ...] = ()
    end_edges: tuple[int, ...] = ()
    end_offsets_m: tuple[float, ...] = ()


class SnapError(ValueError):
    """No drivable edge within the snapping limit."""

    def __init__(self, distance_m: float, limit_m: float) -> None:
        self.distance_m = distance_m
        self.limit_m = limit_m
        super().__init__(
            f"the nearest drivable road is {distance_m:.0f} m away, beyond the snapping "
            f"limit of {limit_m:.0f} m"
        )


def snap(
    index: SegmentIndex,
    lon: float,
    lat: float,
    *,
    max_distance_m: float = MAX_SNAP_M,
) -> Snap:
    """Snap ``(lon, lat)`` to the nearest point of any edge, or to a node within
    :data:`NODE_TOL_M` of it (the module docstring's end-offset rule).

    Raises
    ------
    SnapError
        If the nearest edge is farther than ``max_distance_m``.
    """
    kx, ky, sel, t, px, py, dist = _pieces_near(index, lon, lat, max_distance_m)
    best = int(np.argmin(dist))
    d_best = float(dist[best])
    if d_best > max_distance_m:
        raise SnapError(d_best, max_distance_m)
    near = np.flatnonzero(dist <= d_best + TWIN_TOL_M)
    # One candidate per edge: its nearest piece.
    order = near[np.argsort(dist[near], kind="stable")]
    _, first = np.unique(index.edge[sel][order], return_index=True)
    chosen_local = order[np.sort(first)]
    chosen = sel[chosen_local]
    offsets = index.offset_m[chosen] + t[chosen_local] * index.length_m[chosen]
    edges = index.edge[chosen]
    length = index.edge_length_m[edges]
    e0, o0, l0 = int(edges[0]), float(offsets[0]), float(length[0])
    if min(o0, l0 - o0) <= NODE_TOL_M:
        node = int(index.edge_u[e0] if o0 <= l0 - o0 else index.edge_v[e0])
        return _snap_to_node(index, node, e0, lon, lat, kx, ky)
    # Inside the edge: it and its twins there; a near edge's end is another place (a node
    # up to a metre away), and an end edge there would be driven for nothing.
    inside = (offsets > NODE_TOL_M) & (offsets < length - NODE_TOL_M)
    e_in = tuple(int(e) for e in edges[inside])
    o_in = tuple(float(o) for o in offsets[inside])
    return Snap(
        edges=e_in,
        offsets_m=o_in,
        distance_m=d_best,
        lon=float(lon + px[best] / kx),
        lat=float(lat + py[best] / ky),
        start_edges=e_in,
        start_offsets_m=o_in,
        end_edges=e_in,
        end_offsets_m=o_in,
    )


def _pieces_near(index: SegmentIndex, lon: float, lat: float, max_distance_m: float):
    """The pieces that may lie within ``max_distance_m`` of the point (all of them when
    none does, so that the nearest can be reported), with each one's nearest point: the
    local scales kx, ky (m per degree), the pieces, the fraction along each, that point
    relative to the query (m) and its distance (m)."""
    kx = np.radians(1.0) * EARTH_RADIUS_M * np.cos(np.radians(lat))
    ky = np.radians(1.0) * EARTH_RADIUS_M
    # Only pieces whose bounding box comes within the limit can be within it.
    dlon, dlat = (max_distance_m + TWIN_TOL_M) / kx, (max_distance_m + TWIN_TOL_M) / ky
    near_box = index.near_boxes(lon - dlon, lon + dlon, lat - dlat, lat + dlat)
    sel = near_box if near_box.size else np.arange(index.edge.size)  # else: report the nearest
    lon0, lat0, lon1, lat1 = index.ends(sel)
    x0, y0 = (lon0 - lon) * kx, (lat0 - lat) * ky
    x1, y1 = (lon1 - lon) * kx, (lat1 - lat) * ky
    dx, dy = x1 - x0, y1 - y0
    seg2 = dx * dx + dy * dy
    t = np.clip(np.divide(-(x0 * dx + y0 * dy), seg2, out=np.zeros_like(seg2), where=seg2 > 0),
                0.0, 1.0)  # fmt: skip
    px, py = x0 + t * dx, y0 + t * dy
    return kx, ky, sel, t, px, py, np.hypot(px, py)


@dataclass(frozen=True)
class Nearest:
    """One road near a point: its edge, where on it (m from its start), how far, where."""

    edge: int
    offset_m: float
    distance_m: float
    lon: float
    lat: float


def nearest(index: SegmentIndex, lon: float, lat: float, number: int, *,
            max_distance_m: float = MAX_SNAP_M) -> list[Nearest]:  # fmt: skip
    """The ``number`` roads nearest to ``(lon, lat)`` within ``max_distance_m``, nearest
    first: one entry per road, an edge and its reverse twin counted once (OSRM's
    ``/nearest``). Raises :class:`SnapError` if none is within the limit."""
    kx, ky, sel, t, px, py, dist = _pieces_near(index, lon, lat, max_distance_m)
    order = np.argsort(dist, kind="stable")
    if not order.size or dist[order[0]] > max_distance_m:
        raise SnapError(float(dist[order[0]]) if order.size else float("inf"), max_distance_m)
    out: list[Nearest] = []
    seen: set[tuple[int, int]] = set()
    for k in order.tolist():
        if dist[k] > max_distance_m or len(out) == number:
            break
        e = int(index.edge[sel[k]])
        u, v = int(index.edge_u[e]), int(index.edge_v[e])
        if (u, v) in seen or (v, u) in seen:
            continue
        seen.add((u, v))
        offset = float(index.offset_m[sel[k]] + t[k] * index.length_m[sel[k]])
        out.append(Nearest(e, offset, float(dist[k]), float(lon + px[k] / kx),
                           float(lat + py[k] / ky)))  # fmt: skip
    return out


def _snap_to_node(
    index: SegmentIndex, node: int, found_on: int, lon: float, lat: float, kx: float, ky: float
) -> Snap:
    """The snap of a point at ``node`` (found on edge ``found_on``): starts on the edges out
    of the node, ends on the edges into it."""
    out = np.arange(index.out_ptr[node], index.out_ptr[node + 1])
    into = index.in_edge[index.in_ptr[node] : index.in_ptr[node + 1]]
    out_l, into_l = out.tolist(), into.tolist()
    into_len = index.edge_length_m[into].tolist()
    # The edge the point was found on first (what the answer reports as its edge).
    pairs = [(e, 0.0) for e in out_l] + list(zip(into_l, into_len, strict=True))
    pairs.sort(key=lambda p: p[0] != found_on)
    n_lon, n_lat = float(index.node_lon[node]), float(index.node_lat[node])
    return Snap(
        edges=tuple(e for e, _ in pairs),
        offsets_m=tuple(o for _, o in pairs),
        distance_m=float(np.hypot((n_lon - lon) * kx, (n_lat - lat) * ky)),
        lon=n_lon,
        lat=n_lat,
        node=node,
        start_edges=tuple(out_l),
        start_offsets_m=(0.0,) * len(out_l),
        end_edges=tuple(into_l),
        end_offsets_m=tuple(into_len),
    )


def edge_coords_between(
    index: SegmentIndex, edge_ptr: np.ndarray, edge: int, from_m: float, to_m: float
) -> list[tuple[float, float]]:
    """(lon, lat) vertices of ``edge`` between ``from_m`` and ``to_m`` along it.

    ``edge_ptr`` is the CSR pointer of the index's pieces by edge
    (``np.searchsorted(index.edge, np.arange(n_edges + 1))``).
    """
    lo, hi = int(edge_ptr[edge]), int(edge_ptr[edge + 1])
    if hi == lo:
        return []
    off = index.offset_m[lo:hi]
    ln = index.length_m[lo:hi]

    def point(x: float) -> tuple[float, float]:
        i = int(np.clip(np.searchsorted(off, x, side="right") - 1, 0, hi - lo - 1))
        t = 0.0 if ln[i] <= 0 else min(max((x - off[i]) / ln[i], 0.0), 1.0)
        a_lon, a_lat, b_lon, b_lat = (float(c[0]) for c in index.ends(np.array([lo + i])))
        return (a_lon + t * (b_lon - a_lon), a_lat + t * (b_lat - a_lat))

    mid = np.flatnonzero((off > from_m) & (off < to_m)) + lo
    mid_lon, mid_lat = index.ends(mid)[:2]
    inner = list(zip(mid_lon.tolist(), mid_lat.tolist(), strict=True))
    return [point(from_m), *inner, point(to_m)]


def same_point(a: Snap, b: Snap) -> bool:
    """Whether two snaps are one place of the network: one node, or one edge's points less
    than :data:`NODE_TOL_M` apart (nothing to route between them)."""
    if a.node is not None or b.node is not None:
        return a.node == b.node
    at_b = dict(zip(b.edges, b.offsets_m, strict=True))
    on_a = zip(a.edges, a.offsets_m, strict=True)
    return any(e in at_b and abs(at_b[e] - o) < NODE_TOL_M for e, o in on_a)

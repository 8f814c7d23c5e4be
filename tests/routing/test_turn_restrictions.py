"""OSM turn restrictions obeyed by the router, on the real Krems and Moscow extracts.

Source of the rules: the OSM wiki's Relation:restriction page (``no_*`` forbids the
manoeuvre from-way -> via -> to-way, ``only_*`` forbids every other one out of the
from-way at the via; ``except=*`` exempts the vehicles it names). The manoeuvre of
every relation is read here straight from the extract with pyosmium (not through the
builder): the from-way's node next to the via node, the via, the to-way's node next
to it. Each one is then driven at directly through ``RegionRouter.route``, from the
middle of the from-way's last segment to the middle of the to-way's first one, and
every returned route's geometry is checked for the manoeuvre. Before the builder
applied restrictions, 18 of the 61 relations so driven were broken (Krems: the S5
on-ramp against ``only_straight_on`` 1805935; Moscow: 3 ``no_u_turn``, 2 ``no_*_turn``
and 12 ``only_*``).

Neither extract has a via-way restriction; the two tested here are written for real
Moscow ways (a U-turn across улица Академика Королёва through the 23 m crossover of
улица Дубовой Рощи, way 27634038, and the Новомосковская улица link 27887043) in an
overlay file built with the region, and checked against the same region without them.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections import defaultdict

import numpy as np
import osmium
import pytest

from app.energy import load_vehicle
from app.graph import default_data_dir, load_region, region_from_files
from app.routing.router import RegionRouter, RouteOptions

OPTIONS = RouteOptions(signals="red", k=3)


@functools.cache
def _osm(name: str):
    """Restriction relations, way node lists and node locations of an extract (pyosmium)."""
    path = str(default_data_dir() / "osm" / f"{name}.osm.gz")
    rels = []
    for r in osmium.FileProcessor(path, osmium.osm.RELATION):
        tags = {t.k: t.v for t in r.tags}
        if tags.get("type") == "restriction":
            rels.append((r.id, tags, [(m.type, m.ref, m.role) for m in r.members]))
    ways = {w.id: [n.ref for n in w.nodes] for w in osmium.FileProcessor(path, osmium.osm.WAY)}
    loc = {n.id: (n.location.lon, n.location.lat)
           for n in osmium.FileProcessor(path, osmium.osm.NODE)}  # fmt: skip
    return rels, ways, loc


def _near(a, b, tol_m: float = 0.5) -> bool:
    kx = 111_320.0 * math.cos(math.radians(a[1]))
    return math.hypot((a[0] - b[0]) * kx, (a[1] - b[1]) * 110_540.0) < tol_m


def _on_segment(pt, a, b, tol_m: float = 0.5) -> bool:
    """Is ``pt`` on segment a-b and not at its start ``a``?"""
    kx, ky = 111_320.0 * math.cos(math.radians(a[1])), 110_540.0
    px, py = (pt[0] - a[0]) * kx, (pt[1] - a[1]) * ky
    bx, by = (b[0] - a[0]) * kx, (b[1] - a[1]) * ky
    t = min(max((px * bx + py * by) / max(bx * bx + by * by, 1e-12), 0.0), 1.0)
    return math.hypot(px - t * bx, py - t * by) < tol_m and not _near(pt, a, tol_m)


def _passages(coords, p, n) -> list[tuple]:
    """Where a route's polyline drives p -> n: the vertex after n each time."""
    return [coords[i + 1] for i in range(1, len(coords) - 1)
            if _near(coords[i], n, 1e-3) and _on_segment(coords[i - 1], n, p)]  # fmt: skip


def _mid(a, b, f: float = 0.5):
    return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))


def _routes(rr: RegionRouter, origin, destination):
    so = rr.snap(*origin, max_distance_m=2.0)
    sd = rr.snap(*destination, max_distance_m=2.0)
    routes, _ = rr.route(so, sd, load_vehicle("leaf-2013"), OPTIONS)
    return [rr.path_coordinates(ev.edges, ev.start_offset_m, ev.end_offset_m) for ev in routes]


def _road_segments(region) -> set:
    """Consecutive geometry vertices of every road edge (rounded), i.e. what can be driven."""
    lon = np.round(region.geom_lon, 7)
    lat = np.round(region.geom_lat, 7)
    ptr = region.geom_ptr
    segs = set()
    for e in range(region.n_road_edges):
        pts = list(zip(lon[ptr[e] : ptr[e + 1]], lat[ptr[e] : ptr[e + 1]], strict=True))
        segs.update(itertools.pairwise(pts))
    return segs


def _manoeuvre(ways, mem):
    """(from node, via node, to node) of a via-node restriction, or None."""
    via = [ref for t, ref, role in mem if t == "n" and role == "via"]
    frm = [ref for t, ref, role in mem if t == "w" and role == "from"]
    to = [ref for t, ref, role in mem if t == "w" and role == "to"]
    if len(via) != 1 or len(frm) != 1 or len(to) != 1 or frm[0] not in ways or to[0] not in ways:
        return None
    n, f, t = via[0], ways[frm[0]], ways[to[0]]
    return (f[-2] if f[-1] == n else f[1]), n, (t[1] if t[0] == n else t[-2])


@pytest.mark.parametrize(("name", "parsed", "applied"), [("krems", 9, 5), ("moscow", 106, 52)])
def test_every_restriction_is_obeyed(request, name, parsed, applied):
    region = request.getfixturevalue(name)
    rr = RegionRouter(region)
    rels, ways, loc = _osm(name)
    meta = region.meta["turn_restrictions"]
    assert (meta["parsed"], meta["applied"]) == (parsed, applied) == (len(rels), applied)
    assert meta["applied"] + sum(meta["skipped"].values()) == meta["parsed"]
    assert region.summary()["turn_restrictions"]["applied"] == applied
    applied_ids = set(meta["applied_ids"])
    drivable = _road_segments(region)

    def key(a, b):
        return (tuple(np.round(loc[a], 7)), tuple(np.round(loc[b], 7)))

    # only_* out of one from-way at one via: the allowed to-nodes (Moscow 556949 and
    # 2565863 both say only_straight_on from way 31449173 at node 245890873, onto two
    # different ways: both are allowed).
    allowed = defaultdict(set)
    for rid, tags, mem in rels:
        m = _manoeuvre(ways, mem)
        if rid in applied_ids and tags["restriction"].startswith("only_"):
            allowed[m[:2]].add(m[2])
    driven = 0
    for rid, tags, mem in rels:
        m = _manoeuvre(ways, mem)
        if rid not in applied_ids:
            # Skipped: exempt (except=hgv is not), the manoeuvre is not drivable, or it
            # passes no junction (Krems 909567: only_straight_on where the third way is a
            # service road, so straight on is the only way anyway).
            junction = m is not None and m[1] in set(region.node_osmid.tolist())
            assert (
                m is None
                or tags.get("except")
                or not junction
                or not (key(m[0], m[1]) in drivable and key(m[1], m[2]) in drivable)
            ), rid
            continue
        p, n, q = m
        assert key(p, n) in drivable and key(n, q) in drivable, rid  # it could be driven
        P, N, Q = loc[p], loc[n], loc[q]
        if p == q:  # a U-turn onto the way it came by: from 70 % of the way to 30 %
            origin, destination = _mid(P, N, 0.7), _mid(P, N, 0.3)
        else:
            origin, destination = _mid(P, N), _mid(N, Q)
        for coords in _routes(rr, origin, destination):
            after = _passages(coords, P, N)
            if tags["restriction"].startswith("no_"):
                assert not any(_on_segment(x, N, Q) for x in after), (rid, tags)
            else:
                ok = [loc[x] for x in allowed[(p, n)]]
                assert all(any(_on_segment(x, N, a) for a in ok) for x in after), (rid, tags)
        driven += 1
    assert driven == applied


def test_only_turn_is_taken_when_it_leads_to_the_destination(krems):
    """Krems 1805935, only_straight_on on the S5 at the on-ramp's merge: the route from the
    ramp to the S5 beyond the merge goes straight on (the issue's eco route turned back)."""
    rr = RegionRouter(krems)
    rels, ways, loc = _osm("krems")
    mem = next(m for rid, _t, m in rels if rid == 1805935)
    p, n, q = _manoeuvre(ways, mem)
    for coords in _routes(rr, _mid(loc[p], loc[n]), _mid(loc[n], loc[q])):
        after = _passages(coords, loc[p], loc[n])
        assert after and all(_on_segment(x, loc[n], loc[q]) for x in after)


# Via-way restrictions on real Moscow ways (module docstring): from улица Академика
# Королёва (way 133393872) over the crossover of улица Дубовой Рощи (way 27634038), where
# the only other way on is улица Дубовой Рощи (way 70845597), and back down the other
# carriageway (way 24776073): forbidden by a no_u_turn, or by an only_straight_on.
RELATION = """<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6"><relation id="-1">
<member type="way" ref="133393872" role="from"/><member type="way" ref="27634038" role="via"/>
<member type="way" ref="{to}" role="to"/>
<tag k="type" v="restriction"/><tag k="restriction" v="{value}"/></relation></osm>
"""
U_TURN = (583509118, 250942821, 311976502, 2318331927)  # from-way node, via nodes, to-way node
STRAIGHT = (583509118, 250942821, 311976502, 2318318663)  # onto улица Дубовой Рощи


@pytest.fixture(scope="module", params=[("no_u_turn", 24776073), ("only_straight_on", 70845597)])
def moscow_via(request, graph_cache, tmp_path_factory):
    value, to = request.param
    overlay = tmp_path_factory.mktemp("via") / f"{value}.osm"
    overlay.write_text(RELATION.format(value=value, to=to))
    osm = default_data_dir() / "osm" / "moscow.osm.gz"
    spec = region_from_files(f"moscow-{value.replace('_', '-')}", [osm, overlay], country="RU")
    return load_region(spec, cache_dir=graph_cache)


def _drives(coords, loc, nodes) -> bool:
    """Does the polyline drive the node path ``nodes`` (first and last segments partly)?"""
    pts = [loc[x] for x in nodes]
    for i in range(1, len(coords) - len(pts) + 2):
        inner = coords[i : i + len(pts) - 2]
        if all(_near(c, p, 1e-3) for c, p in zip(inner, pts[1:-1], strict=True)) and (
            _on_segment(coords[i - 1], pts[1], pts[0])
            and _on_segment(coords[i + len(pts) - 2], pts[-2], pts[-1])
        ):
            return True
    return False


def _trip(loc, nodes):
    return _mid(loc[nodes[0]], loc[nodes[1]]), _mid(loc[nodes[-2]], loc[nodes[-1]])


def test_via_way_restrictions(moscow, moscow_via):
    _, _, loc = _osm("moscow")
    meta = moscow_via.meta["turn_restrictions"]
    assert meta["applied"] == moscow.meta["turn_restrictions"]["applied"] + 1
    assert meta["copies"] == 1 and moscow_via.n_edges == moscow_via.n_road_edges + 1
    assert moscow_via.summary()["edges"] == moscow.summary()["edges"]
    plain, restricted = RegionRouter(moscow), RegionRouter(moscow_via)

    # The U-turn through the crossover: the plain graph takes it, the restricted one not.
    assert _drives(_routes(plain, *_trip(loc, U_TURN))[0], loc, U_TURN)
    routes = _routes(restricted, *_trip(loc, U_TURN))
    assert routes and not any(_drives(c, loc, U_TURN) for c in routes)
    # Straight on over the crossover is still the way onto улица Дубовой Рощи.
    assert _drives(_routes(restricted, *_trip(loc, STRAIGHT))[0], loc, STRAIGHT)

    # A destination on the via way itself is reached along the restricted copy.
    so = restricted.snap(*_trip(loc, U_TURN)[0], max_distance_m=2.0)
    sd = restricted.snap(*_mid(loc[U_TURN[1]], loc[U_TURN[2]]), max_distance_m=2.0)
    routes, _ = restricted.route(so, sd, load_vehicle("leaf-2013"), OPTIONS)
    eco = routes[0]
    assert eco.edges[-1] >= moscow_via.n_road_edges  # the copy
    assert moscow_via.edge_original[eco.edges[-1]] in sd.edges
    assert eco.distance_m < 100.0  # straight onto the crossover, not around the blocks
    coords = restricted.path_coordinates(eco.edges, eco.start_offset_m, eco.end_offset_m)
    assert _near(coords[-1], (sd.lon, sd.lat))

    # A node path given to /route/evaluate is lifted onto the copy: straight on has an
    # additive cost, the U-turn none (the copy has no turn onto the other carriageway).
    first = int(moscow_via.node_osmid[moscow_via.edge_u[eco.edges[0]]])
    bundle = restricted.weights(load_vehicle("leaf-2013"), OPTIONS)
    L = moscow_via.edge_length_m
    ids = moscow_via.node_osmid
    node = int(np.searchsorted(ids, U_TURN[2]))
    out = range(moscow_via.node_out_ptr[node], moscow_via.node_out_ptr[node + 1])

    def head_towards(osm_id):  # the graph node at the end of the edge leaving via osm_id
        e = next(e for e in out if _near(moscow_via.edge_coords(e)[1], loc[osm_id]))
        return int(ids[moscow_via.edge_v[e]])

    for path, allowed in ((STRAIGHT, True), (U_TURN, False)):
        edges = restricted.edges_from_nodes([first, *path[1:3], head_towards(path[3])])
        assert edges[1] >= moscow_via.n_road_edges  # onto the crossover: its copy
        cost = restricted.additive_cost(bundle, edges, 0.0, float(L[edges[-1]]))[0]
        assert np.isfinite(cost) == allowed

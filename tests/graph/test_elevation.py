"""Heights where the SRTM tiles put them, across tile borders, with honest coverage.

The reference everywhere is an independent bilinear read of the raw tile: rasterio
reads the whole ``.hgt`` and scipy's ``RegularGridInterpolator`` interpolates between
pixel centres (SRTM pixel centres lie on whole multiples of 3", ../shared/data/README.md).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import rasterio
from rasterio.windows import Window
from scipy.interpolate import RegularGridInterpolator

from app.graph import MAX_ABS_GRADE, STRUCT_NONE, default_data_dir, region_from_files
from app.graph.cache import load_or_build
from app.graph.dem import HEIGHT_MEASURED, HEIGHT_NONE, HEIGHT_VOID_FILLED, load_dem
from app.graph.regions import InputFileError

TILES = {"andorra": "N42E001", "monaco": "N43E007"}


def _tile_zip(name: str):
    return default_data_dir() / "dem" / f"{TILES[name]}.hgt.zip"


def _raw(name: str) -> str:
    return f"/vsizip/{_tile_zip(name)}/{TILES[name]}.hgt"


def _raw_bilinear(name: str) -> RegularGridInterpolator:
    with rasterio.open(_raw(name)) as ds:
        z = ds.read(1).astype(np.float64)
        t = ds.transform
    z[z == -32768] = np.nan
    lat = t.f + (np.arange(z.shape[0]) + 0.5) * t.e
    lon = t.c + (np.arange(z.shape[1]) + 0.5) * t.a
    return RegularGridInterpolator((lat[::-1], lon), z[::-1], method="linear")


@pytest.mark.parametrize("name", ["andorra", "monaco"])
def test_net_rise_matches_raw_tile(name, request):
    """Plain edges (no bridge/tunnel, no clipped piece, |grade| < 12 %): net rise within
    0.5 m (median) and 3 m (p95) of the raw tile (issue 12; the mosaic cut off the SRTM
    grid gave 1.69 / 9.3 m in Andorra and 2.42 / 7.4 m in Monaco). What is left is the
    nodes moved to keep the heights a potential under the 25 % clip."""
    r = request.getfixturevalue(name)
    ref = _raw_bilinear(name)
    h = ref(np.column_stack([r.node_lat, r.node_lon]))
    clipped = np.abs(r.gp_grade) >= MAX_ABS_GRADE - 1e-12
    edge_clipped = np.add.reduceat(clipped.astype(int), r.gp_ptr[:-1]) > 0
    plain = (r.edge_structure == STRUCT_NONE) & ~edge_clipped & (np.abs(r.edge_grade) < 0.12)
    plain &= np.isfinite(h[r.edge_u]) & np.isfinite(h[r.edge_v])
    err = np.abs((r.edge_rise_m - r.edge_fall_m) - (h[r.edge_v] - h[r.edge_u]))[plain]
    med, p95 = np.median(err), np.percentile(err, 95)
    print(f"{name}: {plain.sum()} plain edges, |net rise error| median {med:.3f} m p95 {p95:.3f} m")
    assert plain.sum() > 0.7 * r.n_edges
    assert med <= 0.5 and p95 <= 3.0
    # Node heights are the raw tile's bilinear value, but for those moved to keep every
    # edge within ±25 % between its nodes (heights stay a potential, issue 11).
    moved = np.abs(r.node_elev_m - h) > 1e-6
    print(f"{name}: {moved.sum()} of {r.n_nodes} node heights moved, at most "
          f"{r.meta['max_node_height_change_m']:.1f} m")  # fmt: skip
    assert moved.sum() <= r.meta["nodes_lowered_or_raised"] < 0.15 * r.n_nodes


def _split(tmp_path, overlap: int) -> list:
    """N42E001 cut into four GeoTIFF quadrants at 1.5 E / 42.5 N (through Andorra la
    Vella): ``overlap=1`` shares the border row and column as SRTM tiles do, 0 does not."""
    paths = []
    with rasterio.open(_raw("andorra")) as ds:
        for i, (r0, r1) in enumerate([(0, 601), (601 - overlap, 1201)]):
            for j, (c0, c1) in enumerate([(0, 601), (601 - overlap, 1201)]):
                win = Window(c0, r0, c1 - c0, r1 - r0)
                profile = ds.profile | {
                    "driver": "GTiff", "width": c1 - c0, "height": r1 - r0,
                    "transform": ds.window_transform(win),
                }  # fmt: skip
                path = tmp_path / f"q{overlap}_{i}{j}.tif"
                with rasterio.open(path, "w", **profile) as out:
                    out.write(ds.read(1, window=win), 1)
                paths.append(path)
    return paths


@pytest.mark.parametrize("overlap", [1, 0])
def test_heights_continue_across_tile_borders(andorra, tmp_path, overlap):
    """Four tiles meeting inside Andorra give every node and piece boundary the height
    the single tile gives (to 1e-9 m), whatever order the tiles come in."""
    lon = np.concatenate([andorra.node_lon, andorra.geom_lon])
    lat = np.concatenate([andorra.node_lat, andorra.geom_lat])
    box = (lon.min(), lat.min(), lon.max(), lat.max())
    h0, s0 = load_dem((_tile_zip("andorra"),), box).sample(lon, lat)
    tiles = _split(tmp_path, overlap)
    dem = load_dem(tuple(tiles[::-1]), box)
    h, s = dem.sample(lon, lat)
    near = (np.abs(lon - 1.5) < 0.01) | (np.abs(lat - 42.5) < 0.01)
    print(f"overlap {overlap}: {near.sum()} points within 0.01° of a tile border")
    assert near.sum() > 50
    np.testing.assert_allclose(h, h0, atol=1e-9)
    assert (s == s0).all()


def test_tiles_off_the_grid_are_refused(tmp_path):
    """A tile shifted by half a pixel is not resampled silently: the error names it."""
    with rasterio.open(_raw("monaco")) as ds:
        t = ds.transform
        profile = ds.profile | {"driver": "GTiff", "transform": t @ t.translation(0.5, 0)}
        shifted = tmp_path / "shifted.tif"
        with rasterio.open(shifted, "w", **profile) as out:
            out.write(ds.read(1), 1)
    with pytest.raises(InputFileError, match=r"shifted\.tif: grid is offset"):
        load_dem((_tile_zip("monaco"), shifted), (7.40, 43.72, 7.44, 43.76))


def _punched(tmp_path, holes: list[tuple[int, int, int]]):
    """The Monaco tile as a GeoTIFF with square voids (row, col, size in pixels)."""
    with rasterio.open(_raw("monaco")) as ds:
        z = ds.read(1)
        profile = ds.profile | {"driver": "GTiff"}
    for r, c, n in holes:
        z[r : r + n, c : c + n] = -32768
    path = tmp_path / "monaco_voids.tif"
    with rasterio.open(path, "w", **profile) as out:
        out.write(z, 1)
    return path


def test_voids_small_filled_large_left_empty(monaco, tmp_path):
    """A 3-pixel hole is filled from its rim (off by less than half the relief around it
    on this steep coast); inside a 30-pixel hole (~2.7 km) there is no height at all."""
    ref = _raw_bilinear("monaco")
    lon, lat = monaco.node_lon, monaco.node_lat
    with rasterio.open(_raw("monaco")) as ds:
        t = ds.transform
    rows = np.floor((lat - t.f) / t.e).astype(int)  # the pixel each node lies in
    cols = np.floor((lon - t.c) / t.a).astype(int)
    a, b = 0, int(np.argmax(lon))  # a western and the easternmost node
    holes = [(rows[a] - 1, cols[a] - 1, 3), (rows[b] - 15, cols[b] - 15, 30)]
    path = _punched(tmp_path, holes)
    dem = load_dem((path,), monaco.bbox)
    h, src = dem.sample(lon, lat)
    in_small = (rows == rows[a]) & (cols == cols[a])
    deep = (np.abs(rows - rows[b]) <= 12) & (np.abs(cols - cols[b]) <= 12)
    print(f"small hole: {in_small.sum()} nodes, sources {src[in_small]}; large: {deep.sum()}")
    assert (src[in_small] == HEIGHT_VOID_FILLED).all()
    truth = ref(np.column_stack([lat[in_small], lon[in_small]]))
    with rasterio.open(_raw("monaco")) as ds:
        ring = ds.read(1, window=Window(cols[a] - 2, rows[a] - 2, 5, 5)).astype(float)
    relief = np.ptp(ring[ring > -1000])
    err = np.abs(h[in_small] - truth).max()
    print(f"filled heights off by {err:.1f} m; the terrain spans {relief:.0f} m across the hole")
    assert err < 0.5 * relief
    assert deep.sum() > 0 and (src[deep] == HEIGHT_NONE).all() and np.isnan(h[deep]).all()
    assert dem.voids_filled >= 9 and dem.voids_left > 0


@pytest.fixture(scope="module")
def monaco_west(tmp_path_factory):
    """Monaco with the DEM cut at 7.418 E: about 40 % of its nodes have a height."""
    tmp = tmp_path_factory.mktemp("west")
    with rasterio.open(_raw("monaco")) as ds:
        cut = int((7.418 - ds.transform.c) / ds.transform.a)
        win = Window(0, 0, cut, ds.height)
        profile = ds.profile | {
            "driver": "GTiff", "width": cut, "transform": ds.window_transform(win)
        }  # fmt: skip
        dem = tmp / "monaco_west.tif"
        with rasterio.open(dem, "w", **profile) as out:
            out.write(ds.read(1, window=win), 1)
        east_edge = ds.transform.c + (cut - 0.5) * ds.transform.a  # last pixel centre
    osm = default_data_dir() / "osm" / "monaco.osm.gz"
    spec = region_from_files("monaco-west", [osm], [dem], "MC")
    return load_or_build(spec, tmp / "cache"), east_edge


def test_partial_dem_coverage_is_reported_not_invented(monaco, monaco_west):
    """Coverage = share of nodes with a height, said in the warning; east of the DEM
    no node has a height and the roads are flat; west of it the grades are the full
    tile's."""
    r, east_edge = monaco_west
    elev = r.summary()["elevation"]
    share = (r.node_lon <= east_edge + 1 / 2400).mean()  # half a pixel past the last centre
    print("monaco-west", elev, r.meta["warnings"])
    assert 0.3 < elev["coverage"] < 0.5
    assert elev["coverage"] == pytest.approx(share, abs=0.01)
    assert any(
        f"covers {100 * elev['coverage']:.1f} % of the nodes" in w for w in r.meta["warnings"]
    )
    none = r.node_elev_source == HEIGHT_NONE
    assert (r.node_lon[none] > east_edge - 1e-9).all()
    # East of the cut: flat but where keeping the heights a potential lifts a node
    # (measured: 3.6 m of rise + fall over 440 edges, against 2 194 m with the full tile).
    east = np.flatnonzero(r.edge_min_lon > east_edge + 0.001)
    made_up = (r.edge_rise_m[east] + r.edge_fall_m[east]).sum()
    real = (monaco.edge_rise_m[east] + monaco.edge_fall_m[east]).sum()
    print(f"east of the cut: {east.size} edges, rise + fall {made_up:.1f} m ({real:.0f} m real)")
    assert east.size > 300 and made_up < 0.01 * real
    west = np.flatnonzero(r.edge_max_lon < east_edge - 0.001)
    assert west.size > 50 and r.n_edges == monaco.n_edges
    pieces = np.concatenate([np.arange(r.gp_ptr[e], r.gp_ptr[e + 1]) for e in west])
    np.testing.assert_allclose(r.gp_grade[pieces], monaco.gp_grade[pieces], atol=1e-9)
    # The router's height potential still has a number everywhere.
    assert np.isfinite(r.node_elev_m).all()


def test_region_without_dem_says_so(helsinki):
    s = helsinki.summary()
    assert s["has_elevation"] is False and s["elevation"]["coverage"] == 0.0
    assert (helsinki.node_elev_source == HEIGHT_NONE).all()
    (msg,) = [w for w in s["warnings"] if "no elevation" in w]
    assert "every road is taken as flat" in msg and "--dem" in msg


def test_full_coverage_regions(andorra, monaco):
    for r in (andorra, monaco):
        e = r.summary()["elevation"]
        assert e["coverage"] == 1.0 and e["nodes"]["measured"] == r.n_nodes
        assert not [w for w in r.meta["warnings"] if "DEM covers" in w]
        assert (r.node_elev_source == HEIGHT_MEASURED).all()


def test_envalira_smoothed_climb_against_published_profile(andorra_2013):
    """Andorra la Vella -> Port d'Envalira on CG-2: the published climb is ~27.5 km and
    +1 380 m, max ~9 % (1001puertos.com, "Port d'Envalira"; high-cycling.com: rarely above
    8 %), i.e. almost no descent. Raw SRTM along the road gives +1 668 / −277 m; the
    300 m along-road smoothing (docs/graph.md: +1 446 / −53 m) must keep the ascent
    within 8 % of the published one and the spurious descent under 80 m.

    Measured on the 2013 extract (``andorra-2013``), as the figures above; the 2021
    default's shortest path gives +1 477 / −85 m (issue 19), past the descent bound."""
    import networkx as nx

    r = andorra_2013
    assert r.summary()["elevation"]["smoothing_window_m"] == 300.0

    def nearest(lon, lat):
        return int(np.argmin((r.node_lon - lon) ** 2 + (r.node_lat - lat) ** 2))

    G = nx.DiGraph()
    for e in range(r.n_edges):
        u, v, w = int(r.edge_u[e]), int(r.edge_v[e]), float(r.edge_length_m[e])
        if not G.has_edge(u, v) or G[u][v]["w"] > w:
            G.add_edge(u, v, w=w, e=e)
    path = nx.shortest_path(G, nearest(1.5218, 42.5063), nearest(1.7197, 42.5404), weight="w")
    es = [G[u][v]["e"] for u, v in itertools.pairwise(path)]
    ascent, descent = r.edge_rise_m[es].sum(), r.edge_fall_m[es].sum()
    print(f"Envalira: ascent {ascent:.0f} m, descent {descent:.0f} m")
    assert ascent <= 1.08 * 1380 and descent < 80


@pytest.mark.parametrize("rounds", [0, 3, 2000])
def test_node_heights_within_the_clip_however_few_rounds(andorra_2013, rounds):
    """The node heights the builder keeps are within ±25 % of each other along every edge
    whether or not its averaging rounds converge (on the big region of issue 18, 309 098 of
    1 069 459 edges were still beyond after 2 000 rounds; a loop through them gained energy
    and the weights' negative-cycle repair could not end). Here Andorra's heights with 40
    nodes raised by 150 m, a spike no 3 rounds can smooth; and heights already within the
    limit come back unchanged."""
    from app.graph.build import _consistent_node_heights

    r = andorra_2013
    u, v, length = r.edge_u, r.edge_v, r.edge_length_m
    spiked = r.node_elev_m.copy()
    spiked[np.random.default_rng(18).choice(r.n_nodes, 40, replace=False)] += 150.0
    assert (np.abs(spiked[v] - spiked[u]) > MAX_ABS_GRADE * length + 1.0).sum() > 40
    h, moved = _consistent_node_heights(spiked, u, v, length, rounds=rounds)
    excess = np.abs(h[v] - h[u]) - MAX_ABS_GRADE * length
    print(f"rounds {rounds}: max excess {excess.max():.2e} m, max move {moved.max():.1f} m")
    assert excess.max() <= 1e-6
    assert moved.max() <= 150.0
    same, _ = _consistent_node_heights(r.node_elev_m, u, v, length, rounds=rounds)
    np.testing.assert_allclose(same, r.node_elev_m, atol=1e-6)

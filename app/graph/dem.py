"""Elevation: mosaic DEM tiles on their own grid, fill small voids, sample heights bilinearly.

Tiles are placed on the grid they come on (SRTM: 3" pixels centred on whole
multiples of 3", neighbouring tiles sharing their border row), never resampled.
Each sampled height says where it came from (:data:`HEIGHT_SOURCE_NAMES`):
measured pixels, a small void filled from its rim, or no data at all.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.graph.regions import InputFileError

HEIGHT_NONE, HEIGHT_MEASURED, HEIGHT_VOID_FILLED = 0, 1, 2
HEIGHT_SOURCE_NAMES = ("none", "measured", "void_filled")

VOID_FILL_PX = 5
"""Voids (SRTM -32768) are filled only where they are holes inside measured terrain
whose every pixel lies within 5 pixels (~450 m in SRTM3) of a measured one; larger
voids and ground beyond the tiles stay without height."""

_GRID_TOL_PX = 1e-3  # tiles whose origins differ by a non-integer pixel count are refused


@dataclass(frozen=True)
class Dem:
    """A north-up elevation grid in EPSG:4326 on the tiles' own pixel grid.

    Attributes
    ----------
    elev_m
        Heights (float64, metres), row 0 at the north; NaN where there is no height.
    measured
        True where the height is a measured pixel (not a filled void).
    transform
        Affine transform of pixel *corners* (rasterio convention).
    voids_filled
        How many void pixels were filled from their rim.
    voids_left
        How many void pixels inside the tiles stayed without height (too large to fill).
    """

    elev_m: np.ndarray
    measured: np.ndarray
    transform: object
    voids_filled: int
    voids_left: int

    def sample(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear height (m) at each point and its source code (``HEIGHT_*``).

        A point has a height when the pixel it lies in has one; pixels of its four-pixel
        stencil without height drop out and the weights of the others are renormalised
        (next to a void or the DEM's edge). Elsewhere: NaN, ``HEIGHT_NONE``.
        """
        from scipy.ndimage import map_coordinates

        t = self.transform
        col = (np.ravel(np.asarray(lon, dtype=np.float64)) - t.c) / t.a - 0.5
        row = (np.ravel(np.asarray(lat, dtype=np.float64)) - t.f) / t.e - 0.5
        coords = np.vstack([row, col])
        known = np.isfinite(self.elev_m)

        def interp(grid: np.ndarray) -> np.ndarray:
            return map_coordinates(grid, coords, order=1, mode="constant", cval=0.0)

        weight = interp(known.astype(np.float64))
        weight_measured = interp(self.measured.astype(np.float64))
        total = interp(np.where(known, self.elev_m, 0.0))
        # Only inside the footprint of a pixel with a height: no extrapolation past the
        # DEM's edge or into a void.
        r, c = np.rint(row).astype(np.int64), np.rint(col).astype(np.int64)
        inside = (r >= 0) & (r < known.shape[0]) & (c >= 0) & (c < known.shape[1])
        own = np.zeros(len(row), dtype=bool)
        own[inside] = known[r[inside], c[inside]]
        has = (weight > 1e-9) & own
        height = np.full(weight.shape, np.nan)
        height[has] = total[has] / weight[has]
        source = np.where(
            has & (weight_measured > 1e-9),
            HEIGHT_MEASURED,
            np.where(has, HEIGHT_VOID_FILLED, HEIGHT_NONE),
        ).astype(np.uint8)
        shape = np.shape(lon)
        return height.reshape(shape), source.reshape(shape)


def _gdal_path(path: Path) -> str:
    if path.suffix.lower() == ".zip":
        try:
            with zipfile.ZipFile(path) as zf:
                members = [
                    n for n in zf.namelist() if n.lower().endswith((".hgt", ".tif", ".tiff"))
                ]
                bad = zf.testzip()
        except (OSError, zipfile.BadZipFile) as exc:
            raise InputFileError(path, f"not a readable zip archive ({exc})") from exc
        if bad is not None:
            raise InputFileError(path, f"archive member {bad} is corrupt (CRC check failed)")
        if not members:
            raise InputFileError(path, "archive holds no .hgt or .tif raster")
        return f"/vsizip/{path}/{members[0]}"
    return str(path)


def _open(path: Path):
    import rasterio

    try:
        ds = rasterio.open(_gdal_path(path))
    except rasterio.errors.RasterioIOError as exc:
        reason = str(exc).split("\n")[0]
        raise InputFileError(path, f"not a readable DEM raster ({reason})") from exc
    t = ds.transform
    if ds.crs is not None and not ds.crs.is_geographic:
        ds.close()
        raise InputFileError(path, f"DEM is in {ds.crs}, expected EPSG:4326 (lon/lat)")
    if t.b != 0 or t.d != 0 or t.e >= 0:
        ds.close()
        raise InputFileError(path, "DEM grid is rotated or not north-up")
    return ds


def _fill_small_holes(elev: np.ndarray, measured: np.ndarray, covered: np.ndarray) -> int:
    """Fill, in place, void holes enclosed by measured pixels and at most VOID_FILL_PX deep.

    GDAL's inverse-distance ``fillnodata`` does the filling; which voids are holes (not
    touching ground outside the tiles or the window's border) is decided here.
    """
    from rasterio.fill import fillnodata
    from scipy import ndimage

    voids = covered & ~measured
    if not voids.any():
        return 0
    labels, n = ndimage.label(voids, structure=np.ones((3, 3)))
    outside = ~covered
    outside[0, :] = outside[-1, :] = outside[:, 0] = outside[:, -1] = True
    touching = np.unique(labels[ndimage.binary_dilation(outside, np.ones((3, 3))) & voids])
    depth = ndimage.distance_transform_edt(voids)
    max_depth = ndimage.maximum(depth, labels, index=np.arange(1, n + 1))
    fillable = np.zeros(n + 1, dtype=bool)
    fillable[1:] = max_depth <= VOID_FILL_PX
    fillable[touching] = False
    hole = fillable[labels]
    if not hole.any():
        return 0
    filled = fillnodata(
        np.where(measured, elev, 0.0), mask=measured.astype(np.uint8),
        max_search_distance=float(VOID_FILL_PX + 1), smoothing_iterations=0,
    )  # fmt: skip
    elev[hole] = filled[hole]
    return int(hole.sum())


def load_dem(
    paths: tuple[Path, ...], bounds: tuple[float, float, float, float], margin_deg: float = 0.01
) -> Dem:
    """Mosaic the DEM tiles covering ``bounds`` (min_lon, min_lat, max_lon, max_lat).

    Every tile must lie on the first tile's pixel grid (same resolution, origins a whole
    number of pixels apart), as SRTM tiles do; pixels are copied, not resampled
    (``rasterio.merge`` would resample onto a grid anchored at the requested bounds).
    Where tiles overlap (SRTM's shared border rows) the first measured value is kept.
    """
    from rasterio.windows import Window

    if not paths:
        msg = "load_dem needs at least one DEM file"
        raise ValueError(msg)
    datasets = []
    try:
        for p in paths:
            datasets.append(_open(Path(p)))
        ref = datasets[0].transform
        w, s, e, n = bounds
        c_lo = int(np.floor((w - margin_deg - ref.c) / ref.a))
        c_hi = int(np.ceil((e + margin_deg - ref.c) / ref.a))
        r_lo = int(np.floor((n + margin_deg - ref.f) / ref.e))
        r_hi = int(np.ceil((s - margin_deg - ref.f) / ref.e))
        shape = (r_hi - r_lo, c_hi - c_lo)
        elev = np.full(shape, np.nan)
        measured = np.zeros(shape, dtype=bool)
        covered = np.zeros(shape, dtype=bool)
        for path, ds in zip(paths, datasets, strict=True):
            t = ds.transform
            if not (np.isclose(t.a, ref.a, rtol=1e-9) and np.isclose(t.e, ref.e, rtol=1e-9)):
                msg = f"pixel size {ds.res} differs from {paths[0]}'s {datasets[0].res}"
                raise InputFileError(path, msg, "resample the tiles to one grid (gdalwarp)")
            dc, dr = (t.c - ref.c) / ref.a, (t.f - ref.f) / ref.e
            if abs(dc - round(dc)) > _GRID_TOL_PX or abs(dr - round(dr)) > _GRID_TOL_PX:
                msg = f"grid is offset by a fraction of a pixel from {paths[0]}'s"
                raise InputFileError(path, msg, "resample the tiles to one grid (gdalwarp)")
            # The tile's pixel range in window coordinates, clipped to the window.
            r0, c0 = round(dr) - r_lo, round(dc) - c_lo
            ra, rb = max(r0, 0), min(r0 + ds.height, shape[0])
            ca, cb = max(c0, 0), min(c0 + ds.width, shape[1])
            if ra >= rb or ca >= cb:
                continue
            try:
                arr = ds.read(1, window=Window(ca - c0, ra - r0, cb - ca, rb - ra))
            except Exception as exc:  # GDAL read errors on a damaged file
                raise InputFileError(path, f"DEM pixels unreadable ({exc})") from exc
            arr = arr.astype(np.float64)
            valid = np.isfinite(arr) & (arr > -1000)
            if ds.nodata is not None:
                valid &= arr != ds.nodata
            sub = (slice(ra, rb), slice(ca, cb))
            take = valid & ~measured[sub]
            elev[sub][take] = arr[take]
            measured[sub] |= valid
            covered[sub] = True
    finally:
        for ds in datasets:
            ds.close()
    filled = _fill_small_holes(elev, measured, covered)
    transform = ref @ ref.translation(c_lo, r_lo)
    voids_left = int((covered & ~np.isfinite(elev)).sum())
    return Dem(elev, measured, transform, voids_filled=filled, voids_left=voids_left)

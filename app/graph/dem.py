"""Elevation: read DEM tiles, fill voids, sample heights with bilinear interpolation."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Dem:
    """A north-up elevation grid in EPSG:4326, voids filled.

    Attributes
    ----------
    elev_m
        Heights (float32, metres), row 0 at the north.
    transform
        Affine transform of pixel *corners* (rasterio convention).
    voids_filled
        How many void samples (SRTM -32768 / nodata) were filled by interpolation.
    """

    elev_m: np.ndarray
    transform: object
    voids_filled: int

    def sample(self, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
        """Bilinear height (m) at each point; points off the grid take the nearest edge value."""
        from scipy.ndimage import map_coordinates

        # North-up grid (rasterio.merge output): invert the affine by hand, elementwise.
        t = self.transform
        col = (np.asarray(lon, dtype=np.float64) - t.c) / t.a
        row = (np.asarray(lat, dtype=np.float64) - t.f) / t.e
        # Pixel values sit at pixel centres: shift corner coordinates by half a pixel.
        coords = np.vstack([np.ravel(row) - 0.5, np.ravel(col) - 0.5])
        out = map_coordinates(self.elev_m, coords, order=1, mode="nearest")
        return out.reshape(np.shape(lon))


def _gdal_path(path: Path) -> str:
    if path.suffix.lower() == ".zip":
        with zipfile.ZipFile(path) as zf:
            members = [n for n in zf.namelist() if n.lower().endswith((".hgt", ".tif", ".tiff"))]
        if not members:
            msg = f"DEM archive {path} holds no .hgt or .tif raster"
            raise ValueError(msg)
        return f"/vsizip/{path}/{members[0]}"
    return str(path)


def load_dem(
    paths: tuple[Path, ...], bounds: tuple[float, float, float, float], margin_deg: float = 0.01
) -> Dem:
    """Read and mosaic the DEM tiles covering ``bounds`` (min_lon, min_lat, max_lon, max_lat).

    Voids are filled with rasterio's inverse-distance ``fillnodata`` (GDAL's
    algorithm) rather than hand-written interpolation.
    """
    import rasterio
    from rasterio.fill import fillnodata
    from rasterio.merge import merge

    w, s, e, n = bounds
    box = (w - margin_deg, s - margin_deg, e + margin_deg, n + margin_deg)
    datasets = [rasterio.open(_gdal_path(Path(p))) for p in paths]
    try:
        nodata = datasets[0].nodata if datasets[0].nodata is not None else -32768
        mosaic, transform = merge(datasets, bounds=box, nodata=nodata)
    finally:
        for ds in datasets:
            ds.close()
    band = mosaic[0].astype(np.float32)
    valid = (band != nodata) & (band > -1000)
    voids = int((~valid).sum())
    if voids == band.size:
        msg = f"DEM files {[str(p) for p in paths]} hold no valid height inside {box}"
        raise ValueError(msg)
    if voids:
        band = fillnodata(band, mask=valid.astype(np.uint8), max_search_distance=200)
        still = ~np.isfinite(band) | (band <= -1000)
        if still.any():  # beyond the search distance: the mean of valid samples
            band[still] = float(band[valid].mean())
    return Dem(elev_m=band, transform=transform, voids_filled=voids)

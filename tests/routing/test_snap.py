"""The snap's pre-filter: a grid of the pieces' corners, against a full scan."""

from __future__ import annotations

import numpy as np


def test_the_grid_finds_exactly_the_boxes_a_full_scan_finds(andorra):
    """The pre-filter's grid of the pieces' south-west corners (``near_boxes``) returns the
    same pieces, in the same order, as testing every piece's box (the snap's candidates
    and so its answer do not depend on the window)."""
    from app.routing.snap import build_segment_index

    index = build_segment_index(andorra)

    a_lon, a_lat, b_lon, b_lat = index.ends(np.arange(index.edge.size))
    min_lon, max_lon = np.minimum(a_lon, b_lon), np.maximum(a_lon, b_lon)
    min_lat, max_lat = np.minimum(a_lat, b_lat), np.maximum(a_lat, b_lat)

    def scan(lon0, lon1, lat0, lat1):  # every piece's box
        return np.flatnonzero(
            (max_lon >= lon0) & (min_lon <= lon1) & (max_lat >= lat0) & (min_lat <= lat1)
        )  # fmt: skip

    rng = np.random.default_rng(3)
    lon0, lat0, lon1, lat1 = andorra.bbox
    for _ in range(300):
        lon, lat = rng.uniform(lon0 - 0.01, lon1 + 0.01), rng.uniform(lat0 - 0.01, lat1 + 0.01)
        d = rng.choice([1e-4, 3e-3, 0.02, 0.3])  # a few metres to the whole region
        box = (lon - d, lon + d, lat - d, lat + d)
        assert np.array_equal(index.near_boxes(*box), scan(*box))

"""EPA drive cycles read from the installed FASTSim package (no copies in this repository)."""

from __future__ import annotations

import functools

import numpy as np

from app.profile import SpeedProfile

CYCLES = ("udds", "udds505", "hwfet")
"""Names accepted by :func:`load_cycle`: ``udds505`` is the UDDS's first 505 s."""


@functools.cache
def _fastsim_cycle(resource: str) -> tuple[np.ndarray, np.ndarray]:
    import fastsim  # slow import: only when a cycle is asked for

    d = fastsim.Cycle.from_resource(resource).to_dict()
    return (
        np.asarray(d["time_seconds"], dtype=np.float64),
        np.asarray(d["speed_meters_per_second"], dtype=np.float64),
    )


def load_cycle(name: str) -> SpeedProfile:
    """The named EPA cycle as a level-road profile (1 Hz, FASTSim's ``udds.csv``/``hwfet.csv``)."""
    if name not in CYCLES:
        msg = f"unknown cycle {name!r}; available: {', '.join(CYCLES)}"
        raise ValueError(msg)
    t, v = _fastsim_cycle("hwfet.csv" if name == "hwfet" else "udds.csv")
    if name == "udds505":
        keep = t <= 505.0
        t, v = t[keep], v[keep]
    return SpeedProfile.from_speed_trace(t, v, meta={"source": f"fastsim {name}"})

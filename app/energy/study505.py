"""The "505" study (thesis §1.6 and §2.6): the UDDS's first 505 s against its synthesis.

The 505 has five stop-to-stop hills. Each is synthesized with the Calibrated
Hill Model over the hill's own distance and duration (a constrained mode,
``solve_cruise_speed``) at the hill's peak acceleration, raised in 0.05 m/s²
steps where that acceleration cannot meet the hill's average speed (the thesis
did so for hill 4). The synthesized hills are placed at the cycle's own start
times, so the idle periods (and the accessory energy) are the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.energy.cycles import load_cycle
from app.profile import SpeedProfile
from app.synthesis import DriverModel, UnreachableDurationError, solve_cruise_speed, synthesize_mode

ACCEL_STEP_MPS2 = 0.05


@dataclass(frozen=True)
class Hill:
    index: int
    t_start_s: float
    t_end_s: float
    distance_m: float
    peak_accel_mps2: float
    synth_accel_mps2: float
    cruise_mps: float

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


def split_hills(cycle: SpeedProfile) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1]`` of the stop-to-stop hills (rest sample to rest sample)."""
    moving = cycle.v_mps > 0
    edges = np.flatnonzero(np.diff(moving.astype(np.int8)))
    starts, ends = edges[0::2], edges[1::2] + 1
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=False)]


def synthesize_505(
    cycle: SpeedProfile | None = None,
    *,
    dt_s: float = 0.1,
    accel_scale: float = 1.0,
    moving_time: bool = True,
) -> tuple[SpeedProfile, list[Hill]]:
    """The synthesized 505 and its hills.

    Parameters
    ----------
    moving_time
        True (the thesis's recipe, reproduces its 3.4 %): a hill lasts from its
        first to its last sample with non-zero speed, so the mode is 2 s shorter
        than rest-to-rest and cruises faster. False: from the last rest sample
        before to the first rest sample after (a "direct" reconstruction, ≈ 6 %).
    accel_scale
        Multiplies every hill's peak acceleration (driver aggressiveness study).
    """
    cycle = cycle or load_cycle("udds505")
    ts, vs, accs = [np.array([cycle.t_s[0]])], [np.zeros(1)], [np.zeros(1)]
    hills = []
    for k, (i0, i1) in enumerate(split_hills(cycle), start=1):
        j0, j1 = (i0 + 1, i1 - 1) if moving_time else (i0, i1)
        t0, t1 = float(cycle.t_s[j0]), float(cycle.t_s[j1])
        dist = float(cycle.x_m[i1] - cycle.x_m[i0])
        peak = float(cycle.a_mps2[i0 + 1 : i1 + 1].max())
        accel = peak * accel_scale
        while True:
            drv = DriverModel(accel)
            try:
                vc = solve_cruise_speed(dist, t1 - t0, drv)
                break
            except UnreachableDurationError:
                accel += ACCEL_STEP_MPS2
        mode = synthesize_mode(dist, vc, drv, dt_s=dt_s)
        hills.append(Hill(k, t0, t1, dist, peak, accel, vc))
        # the mode lasts t1 - t0 exactly: place it at the hill's start, after the rest
        first = 1 if abs(ts[-1][-1] - t0) < 1e-9 else 0
        ts.append(t0 + mode.t_s[first:])
        vs.append(mode.v_mps[first:])
        accs.append(mode.a_mps2[first:])
    if cycle.t_s[-1] > ts[-1][-1] + 1e-9:
        ts.append(np.array([cycle.t_s[-1]]))
        vs.append(np.zeros(1))
        accs.append(np.zeros(1))
    t, v, a = np.concatenate(ts), np.concatenate(vs), np.concatenate(accs)
    x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    prof = SpeedProfile(
        t_s=t,
        x_m=x,
        v_mps=v,
        a_mps2=a,
        grade=np.zeros_like(t),
        meta={"source": "synthesized udds505"},
    )
    return prof, hills

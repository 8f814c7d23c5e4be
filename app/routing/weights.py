"""Additive energy and time weights of a region for one vehicle, driver and signal case.

MODEL.md §5: a route's synthesized energy is, to good accuracy, the sum of

* a *cruise* weight per edge: the predictive battery energy (traction with
  the conditional powertrain coefficient, plus accessory power) of driving
  the edge at its speed limit over its grade profile, and its time ``L/v``;
* a *transition* weight per turn (pair of consecutive edges): the extra
  energy and time of the speed change or stop between them over cruising
  the same distance — braking into a slower edge happens at the end of the
  first, accelerating into a faster one at the start of the second, a stop
  is a brake to rest, a dwell and a launch;
* a *start* weight (launch from rest) and an *end* weight (brake to rest) per
  edge, for the route's ends.

Transitions are synthesized with the Calibrated Hill Model once per pair of
distinct speed limits in the region and evaluated on a grid of grades; each
turn then reads its value by linear interpolation in the grade of the stretch
where the transition happens (the last grade piece of the edge braked on, the
first of the edge accelerated on). The whole computation is a few table
look-ups per turn, vectorized over the region.

What the additive model cannot see: an edge shorter than the transition it
must hold (the plateau never develops, and the accelerations of consecutive
short edges merge). The planner therefore re-synthesizes every candidate
end to end and ranks by that; these weights only choose the candidates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.graph.region import RegionGraph
from app.routing.plan import stop_dwell_s
from app.synthesis import DriverModel, accel_pieces
from app.synthesis.trajectory import Trajectory

# Battery power (W) from speed (m/s), acceleration (m/s²) and grade, broadcasting: the
# predictive traction power at the terminals plus the accessory load.
PowerFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

GRADE_GRID = np.linspace(-0.30, 0.30, 61)
"""Grades at which transitions are tabulated (1 % steps; graph grades are clipped to ±25 %)."""
TRANSITION_DT_S = 0.05
SIGNAL_MODES = ("red", "green", "expected")


@dataclass(frozen=True)
class Weights:
    """Additive weights of every edge and turn (energies in J, times in s).

    ``turn_*`` are indexed like ``region.turn_from_edge``; ``edge_*``,
    ``start_*`` and ``end_*`` like the edges.
    """

    edge_energy_j: np.ndarray
    edge_time_s: np.ndarray
    turn_energy_j: np.ndarray
    turn_time_s: np.ndarray
    start_energy_j: np.ndarray
    start_time_s: np.ndarray
    end_energy_j: np.ndarray
    end_time_s: np.ndarray

    def arc_energy_j(self, turn_to_edge: np.ndarray) -> np.ndarray:
        """Weight of each turn-graph arc: the transition plus the cruise of the edge entered."""
        return self.turn_energy_j + self.edge_energy_j[turn_to_edge]

    def arc_time_s(self, turn_to_edge: np.ndarray) -> np.ndarray:
        return self.turn_time_s + self.edge_time_s[turn_to_edge]


@dataclass(frozen=True)
class TransitionTable:
    """Extra energy (J, per grade) and time (s) of every speed change between tabulated speeds.

    ``accel_j[i, j, g]``: launching from ``speeds[i]`` to ``speeds[j] > speeds[i]`` on grade
    ``GRADE_GRID[g]``, over cruising its distance at ``speeds[j]``;
    ``decel_j[i, j, g]``: braking from ``speeds[j]`` to ``speeds[i]``, over cruising at
    ``speeds[j]``. Entries with ``i >= j`` are 0.
    """

    speeds_mps: np.ndarray
    accel_j: np.ndarray
    decel_j: np.ndarray
    accel_s: np.ndarray
    decel_s: np.ndarray
    distance_m: np.ndarray

    def index(self, speed_mps: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.speeds_mps, speed_mps)

    @staticmethod
    def _grade_lookup(table: np.ndarray, i, j, grade) -> np.ndarray:
        pos = np.clip((np.asarray(grade) - GRADE_GRID[0]) / (GRADE_GRID[1] - GRADE_GRID[0]),
                      0.0, len(GRADE_GRID) - 1.000001)  # fmt: skip
        g0 = np.floor(pos).astype(np.int64)
        w = pos - g0
        return table[i, j, g0] * (1.0 - w) + table[i, j, g0 + 1] * w

    def accel(self, i_from, i_to, grade):
        """Extra energy (J) and time (s) of speeding up from speed index ``i_from`` to ``i_to``."""
        up = i_to > i_from
        lo, hi = np.where(up, i_from, 0), np.where(up, i_to, 0)
        e = np.where(up, self._grade_lookup(self.accel_j, lo, hi, grade), 0.0)
        return e, np.where(up, self.accel_s[lo, hi], 0.0)

    def decel(self, i_from, i_to, grade):
        """Extra energy (J) and time (s) of slowing from speed index ``i_from`` to ``i_to``."""
        down = i_to < i_from
        lo, hi = np.where(down, i_to, 0), np.where(down, i_from, 0)
        e = np.where(down, self._grade_lookup(self.decel_j, lo, hi, grade), 0.0)
        return e, np.where(down, self.decel_s[lo, hi], 0.0)


def transition_table(
    speeds_mps: np.ndarray, driver: DriverModel, power: PowerFn
) -> TransitionTable:
    """Synthesize and evaluate every speed change between the given speeds (0 included)."""
    speeds = np.unique(np.concatenate(([0.0], np.asarray(speeds_mps, dtype=np.float64))))
    m, n_g = len(speeds), len(GRADE_GRID)
    accel_j = np.zeros((m, m, n_g))
    decel_j = np.zeros((m, m, n_g))
    accel_s = np.zeros((m, m))
    decel_s = np.zeros((m, m))
    dist = np.zeros((m, m))
    grade = GRADE_GRID[:, None]
    for i in range(m):
        for j in range(i + 1, m):
            v_lo, v_hi = speeds[i], speeds[j]
            traj = Trajectory(v_lo)
            traj.extend(accel_pieces(v_hi - v_lo, driver))
            t, x, v, a = traj.sample(TRANSITION_DT_S)
            duration, d = float(t[-1]), float(x[-1])
            cruise_e = d / v_hi * power(np.array(v_hi), np.array(0.0), GRADE_GRID)
            # Braking is the time mirror of the launch: same speeds reversed, acceleration negated.
            p_up = power(v[None, :], a[None, :], grade)
            p_down = power(v[None, ::-1], -a[None, ::-1], grade)
            dt = np.diff(t)[None, :]
            e_up = np.sum(0.5 * (p_up[:, 1:] + p_up[:, :-1]) * dt, axis=1)
            e_down = np.sum(0.5 * (p_down[:, 1:] + p_down[:, :-1]) * dt, axis=1)
            accel_j[i, j] = e_up - cruise_e
            decel_j[i, j] = e_down - cruise_e
            accel_s[i, j] = decel_s[i, j] = duration - d / v_hi
            dist[i, j] = d
    return TransitionTable(speeds, accel_j, decel_j, accel_s, decel_s, dist)


def _first_last_grades(region: RegionGraph) -> tuple[np.ndarray, np.ndarray]:
    ptr = region.gp_ptr
    has = np.diff(ptr) > 0
    first = np.where(has, region.gp_grade[np.minimum(ptr[:-1], len(region.gp_grade) - 1)],
                     region.edge_grade)  # fmt: skip
    last = np.where(has, region.gp_grade[np.maximum(ptr[1:] - 1, 0)], region.edge_grade)
    return first, last


def cruise_energy_j(region: RegionGraph, power: PowerFn) -> np.ndarray:
    """Energy (J) of cruising every edge at its speed limit over its grade profile."""
    v_edge = region.edge_speed_kph / 3.6
    ptr = region.gp_ptr
    n_pieces = np.diff(ptr)
    edge_of_piece = np.repeat(np.arange(region.n_edges), n_pieces)
    nxt = np.append(region.gp_offset_m[1:], 0.0)
    is_last = np.zeros(len(region.gp_offset_m), dtype=bool)
    is_last[ptr[1:][n_pieces > 0] - 1] = True
    end = np.where(is_last, region.edge_length_m[edge_of_piece], nxt)
    piece_len = np.maximum(end - region.gp_offset_m, 0.0)
    v = v_edge[edge_of_piece]
    e_piece = piece_len / v * power(v, np.zeros_like(v), np.asarray(region.gp_grade))
    energy = np.bincount(edge_of_piece, weights=e_piece, minlength=region.n_edges)
    # Edges without a grade profile (none in built regions) cruise at their net grade.
    bare = n_pieces == 0
    if np.any(bare):
        vb = v_edge[bare]
        energy[bare] = (
            region.edge_length_m[bare] / vb * power(vb, np.zeros_like(vb), region.edge_grade[bare])
        )
    return energy


def compute_weights(
    region: RegionGraph,
    driver: DriverModel,
    power: PowerFn,
    accessory_w: float,
    *,
    signals: str = "red",
    p_red: float = 0.5,
) -> Weights:
    """Cruise, transition, start and end weights of ``region`` (module docstring).

    Parameters
    ----------
    power
        Battery power including accessory load, W (see :data:`PowerFn`).
    accessory_w
        The accessory load alone, W: what standing at a stop costs per second.
    signals
        ``"red"`` (every signal stops, 25 s), ``"green"`` (none does) or
        ``"expected"`` (each stops with probability ``p_red``: expected energy and time).
    """
    if signals not in SIGNAL_MODES:
        msg = f"signals must be one of {', '.join(SIGNAL_MODES)}, got {signals!r}"
        raise ValueError(msg)
    v_edge = region.edge_speed_kph / 3.6
    table = transition_table(np.unique(v_edge), driver, power)
    idx = table.index(v_edge)
    g_first, g_last = _first_last_grades(region)
    edge_energy = cruise_energy_j(region, power)
    edge_time = region.edge_length_m / v_edge

    a, b = region.turn_from_edge, region.turn_to_edge
    ia, ib = idx[a], idx[b]
    # Free-flowing turn: brake at the end of a (to b's speed) or launch on b (from a's).
    e_dec, t_dec = table.decel(ia, ib, g_last[a])
    e_acc, t_acc = table.accel(ia, ib, g_first[b])
    free_e, free_t = e_dec + e_acc, t_dec + t_acc
    # Stopping turn: brake a to rest, dwell, launch b from rest.
    zero = np.zeros_like(ia)
    s_dec_e, s_dec_t = table.decel(ia, zero, g_last[a])
    s_acc_e, s_acc_t = table.accel(zero, ib, g_first[b])
    stop_e, stop_t = s_dec_e + s_acc_e, s_dec_t + s_acc_t

    # The red and green cases, blended by the probability of "red" (1, 0 or p_red): the
    # same rule as the planner's, from the same stop_dwell_s, so weights and plans agree.
    code = region.edge_end_stop[a]
    p = {"red": 1.0, "green": 0.0, "expected": p_red}[signals]
    turn_e = np.zeros(len(a))
    turn_t = np.zeros(len(a))
    for weight, red in ((p, True), (1.0 - p, False)):
        if weight == 0.0:
            continue
        dwell_of_code = [stop_dwell_s(c, red=red) for c in range(int(code.max(initial=0)) + 1)]
        stops = np.array([d is not None for d in dwell_of_code])[code]
        dwell = np.array([d or 0.0 for d in dwell_of_code])[code]
        turn_e += weight * np.where(stops, stop_e + dwell * accessory_w, free_e)
        turn_t += weight * np.where(stops, stop_t + dwell, free_t)

    start_e, start_t = table.accel(np.zeros_like(idx), idx, g_first)
    end_e, end_t = table.decel(idx, np.zeros_like(idx), g_last)
    return Weights(edge_energy, edge_time, turn_e, turn_t, start_e, start_t, end_e, end_t)

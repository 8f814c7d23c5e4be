"""Search core on synthetic grid turn graphs: reweighting, one query, k = 3 alternatives.

Two grids of two-way streets (vertex = directed segment, arc = turn, no
U-turns): ~3k vertices (Andorra's turn graph is ~2.5–3k vertices, ~6–8k arcs)
and ~30k (10×). Energy per arc from random node elevations: a positive load
plus the climb of the segment entered, propulsion charged at 1/η (η drawn per
arc, 0.5–0.9, like the predictive model's state-dependent cruise/accel
coefficients), regeneration credited at 0.74. The physical potential given to
:func:`reweight` is ``mgh / 0.75``, which, like the real one on Andorra
(docs/model.md §5), leaves about 1 % of arcs negative for the Bellman–Ford pass.
"no phi" is the worst case (Johnson alone on every downhill chain). Query
pairs are seeded random vertex pairs; the endpoints are both directions of an
origin and of a destination street, with partial-edge costs, as the planner
will pass them.
"""

from __future__ import annotations

import time

import numpy as np

from app.routing import TurnGraph, alternatives, reweight, shortest_path


def grid_turn_graph(side: int, rng: np.random.Generator):
    """Grid turn graph; returns graph, energy kWh, time s, length m, phi kWh."""
    idx = np.arange(side * side).reshape(side, side)
    a = np.concatenate((idx[:, :-1].ravel(), idx[:-1, :].ravel()))
    b = np.concatenate((idx[:, 1:].ravel(), idx[1:, :].ravel()))
    seg_u = np.stack((a, b), axis=1).ravel()  # segment 2i = a→b, 2i+1 = b→a
    seg_v = np.stack((b, a), axis=1).ravel()
    n = seg_u.size
    order = np.argsort(seg_u, kind="stable")
    starts = np.searchsorted(seg_u[order], np.arange(side * side))
    counts = np.bincount(seg_u, minlength=side * side)
    # Every segment i continues into every segment leaving its head node.
    reps = counts[seg_v]
    arc_from = np.repeat(np.arange(n), reps)
    offs = np.arange(arc_from.size) - np.repeat(np.cumsum(reps) - reps, reps)
    arc_to = order[np.repeat(starts[seg_v], reps) + offs]
    keep = seg_v[arc_to] != seg_u[arc_from]  # no U-turns
    arc_from, arc_to = arc_from[keep], arc_to[keep]

    length = rng.uniform(60.0, 400.0, n // 2).repeat(2)
    speed = rng.choice([8.3, 13.9, 22.2], size=n // 2).repeat(2)
    height = np.cumsum(rng.normal(0, 4.0, side * side)).reshape(side, side)  # rolling terrain, m
    height = height.ravel()
    mgh = 1600 * 9.81 / 3.6e6  # kWh per m of climb
    raw = 1.4e-4 * length[arc_to] + mgh * (height[seg_v[arc_to]] - height[seg_u[arc_to]])
    eta = rng.uniform(0.5, 0.9, arc_to.size)
    energy = np.where(raw > 0, raw / eta, raw * 0.74)
    duration = length[arc_to] / speed[arc_to]
    phi = mgh * height[seg_v] / 0.75
    return TurnGraph(arc_from, arc_to, n_vertices=n), energy, duration, length, phi


def _ms(samples) -> tuple[float, float]:
    s = np.asarray(samples) * 1e3
    return float(np.percentile(s, 50)), float(np.percentile(s, 95))


def main() -> None:
    rng = np.random.default_rng(5)
    print(
        f"{'side':>5} {'vertices':>8} {'arcs':>7} {'neg %':>6} {'after phi %':>11} "
        f"{'reweight ms':>11} {'no-phi ms':>9} {'time-set ms':>11} "
        f"{'query p50/p95 ms':>17} {'k=3 p50/p95 ms':>15} {'routes':>6}"
    )
    for side in (28, 88):
        g, energy, duration, length, phi = grid_turn_graph(side, rng)
        t0 = time.perf_counter()
        rw = reweight(g, energy, phi=phi)
        t_rw = time.perf_counter() - t0
        t0 = time.perf_counter()
        reweight(g, energy)
        t_nophi = time.perf_counter() - t0
        t0 = time.perf_counter()
        reweight(g, duration)
        t_time = time.perf_counter() - t0

        q_rng = np.random.default_rng(side)
        pairs = q_rng.integers(0, g.n_vertices // 2, size=(60, 2)) * 2
        single, alts, n_routes = [], [], []
        for o, d in pairs:
            sources, targets = [o, o + 1], [d, d + 1]
            s_cost = q_rng.uniform(-0.01, 0.02, 2)
            t_cost = q_rng.uniform(-0.01, 0.02, 2)
            kw = {"source_costs": s_cost, "target_costs": t_cost}
            t0 = time.perf_counter()
            shortest_path(rw, sources, targets, **kw)
            single.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            routes = alternatives(rw, sources, targets, vertex_length_m=length, k=3, **kw)
            alts.append(time.perf_counter() - t0)
            n_routes.append(len(routes))
        q50, q95 = _ms(single)
        a50, a95 = _ms(alts)
        print(
            f"{side:>5} {g.n_vertices:>8} {g.n_arcs:>7} {100 * rw.n_negative / g.n_arcs:>6.1f} "
            f"{100 * rw.n_negative_after_phi / g.n_arcs:>11.2f} {t_rw * 1e3:>11.2f} "
            f"{t_nophi * 1e3:>9.2f} {t_time * 1e3:>11.2f} "
            f"{f'{q50:.2f}/{q95:.2f}':>17} {f'{a50:.2f}/{a95:.2f}':>15} "
            f"{np.mean(n_routes):>6.2f}"
        )


if __name__ == "__main__":
    main()

"""Synthesis throughput: random route plans and real Andorra paths into 10 Hz profiles.

Two cases:

* seeded random plans of 10–500 segments with real-world-like limits
  (30–130 km/h), lengths (10–800 m) and a stop every ~8 segments: the median
  time to plan the plateaus and to synthesize the profile;
* the router's case: ~200 seeded shortest paths of 30–150 edges on the
  Andorra graph, planned with :func:`app.routing.path_plan.path_plan` (signals red)
  and synthesized as ``POST /route`` does (2.5 m/s², 0.1 s, grade breaks
  sampled): the median and p95 per call, each plan timed as the best of 3,
  printed with the figures measured before the fast path (docs/synthesis.md).
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from app.synthesis import DriverModel, Segment, plan_plateaus, synthesize_route


def _plan(rng: np.random.Generator, n: int) -> list[Segment]:
    limits = rng.choice([30.0, 50.0, 70.0, 90.0, 110.0, 130.0], size=n)
    lengths = rng.uniform(10.0, 800.0, size=n)
    stops = rng.random(n) < 0.12
    return [
        Segment.kph(float(length), float(kph), stop_at_end=bool(s), dwell_s=25.0 if s else 0.0)
        for length, kph, s in zip(lengths, limits, stops, strict=True)
    ]


def andorra_paths(
    n_paths: int = 200, *, min_edges: int = 30, max_edges: int = 150, seed: int = 11
) -> list[list[int]]:
    """Seeded shortest paths (edge indices, by length) of ``min_edges``–``max_edges`` edges."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from app.graph import load_region

    r = load_region("andorra")
    u = np.asarray(r.edge_u, dtype=np.int64)
    v = np.asarray(r.edge_v, dtype=np.int64)
    length = np.asarray(r.edge_length_m, dtype=np.float64)
    # The shortest edge between each node pair stands for the pair.
    order = np.lexsort((length, v, u))
    first = np.r_[True, (u[order][1:] != u[order][:-1]) | (v[order][1:] != v[order][:-1])]
    best = order[first]
    edge_of = {(int(u[e]), int(v[e])): int(e) for e in best}
    graph = csr_matrix((length[best] + 1e-9, (u[best], v[best])), shape=(r.n_nodes, r.n_nodes))
    rng = np.random.default_rng(seed)
    paths: list[list[int]] = []
    while len(paths) < n_paths:
        src = int(rng.integers(r.n_nodes))
        dist, pred = dijkstra(graph, indices=src, return_predecessors=True)
        for dst in rng.permutation(np.flatnonzero(np.isfinite(dist)))[:20]:
            nodes = [int(dst)]
            while nodes[-1] != src:
                nodes.append(int(pred[nodes[-1]]))
            if min_edges <= len(nodes) - 1 <= max_edges:
                nodes.reverse()
                paths.append([edge_of[(a, b)] for a, b in itertools.pairwise(nodes)])
                if len(paths) == n_paths:
                    break
    return paths


def andorra_plans(n_paths: int = 200, *, seed: int = 11) -> list:
    """:class:`~app.routing.path_plan.PathPlan` of each of :func:`andorra_paths` (signals red)."""
    from app.graph import load_region
    from app.routing.path_plan import path_plan

    region = load_region("andorra")
    return [path_plan(region, p, red=True) for p in andorra_paths(n_paths, seed=seed)]


def synthesize_plan(plan, driver: DriverModel):
    """The router's call (``app.routing.router``): 0.1 s, grade breaks sampled."""
    return synthesize_route(
        plan.segments,
        driver,
        dt_s=0.1,
        grade_breaks_m=plan.grade_breaks_m,
        grade_values=plan.grade_values,
        sample_grade_breaks=True,
    )


def _random_case(driver: DriverModel) -> None:
    rng = np.random.default_rng(7)
    print(f"{'segments':>8} {'plan ms':>9} {'synthesize ms':>14} {'samples':>9} {'µs/segment':>11}")
    for n in (10, 50, 100, 500):
        plans = [_plan(rng, n) for _ in range(20)]
        t_plan, t_full, samples = [], [], []
        for segs in plans:
            t0 = time.perf_counter()
            plan_plateaus(segs, driver)
            t1 = time.perf_counter()
            prof = synthesize_route(segs, driver, dt_s=0.1)
            t2 = time.perf_counter()
            t_plan.append(t1 - t0)
            t_full.append(t2 - t1)
            samples.append(prof.n_samples)
        med_full = float(np.median(t_full))
        print(
            f"{n:>8} {np.median(t_plan) * 1e3:>9.2f} {med_full * 1e3:>14.2f} "
            f"{int(np.median(samples)):>9} {med_full / n * 1e6:>11.1f}"
        )


def _andorra_case(driver: DriverModel, repeats: int = 3) -> None:
    plans = andorra_plans()
    for plan in plans[:10]:  # warm-up
        synthesize_plan(plan, driver)
    per_call, samples = [], []
    for plan in plans:
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            prof = synthesize_plan(plan, driver)
            best = min(best, time.perf_counter() - t0)
        per_call.append(best)
        samples.append(prof.n_samples)
    ms = np.array(per_call) * 1e3
    edges = np.array([len(p.segments) for p in plans])
    print(
        f"\nAndorra paths: {len(plans)} plans of {edges.min()}–{edges.max()} edges "
        f"(median {int(np.median(edges))}), median {int(np.median(samples))} samples"
    )
    print(
        f"synthesize_route per call: median {np.median(ms):.2f} ms, "
        f"p95 {np.percentile(ms, 95):.2f} ms, max {ms.max():.2f} ms "
        f"(best of {repeats} per plan)"
    )
    print(BEFORE_FAST_PATH)


BEFORE_FAST_PATH = (
    "before the fast path (16cabc6, same case, same machine, alternating runs): "
    "median 1.4-2.0 ms, p95 3.0-4.4 ms; interleaved in one process, "
    "old / new per plan: 1.6x at the median, p95 3.0-3.4 -> 1.5-1.7 ms"
)
"""Recorded in docs/synthesis.md (Throughput); the old code is no longer in the tree."""


def main() -> None:
    driver = DriverModel(2.5)
    _random_case(driver)
    _andorra_case(driver)


if __name__ == "__main__":
    main()

"""Routing: generic exact search on the turn graph (docs/model.md §5).

:mod:`app.routing.search` knows no physics: a :class:`TurnGraph` (topology),
:func:`reweight` (any-sign weights to non-negative reduced weights by a
physical potential and Johnson's Bellman–Ford pass), :func:`shortest_path`
(multi-source/multi-target Dijkstra, costs reported in the original weights).
:mod:`app.routing.alternatives` builds diverse candidates on top of it.
"""

from app.routing.alternatives import (
    Candidate,
    alternatives,
    candidate_routes,
    k_shortest_simple_paths,
    overlap_length_m,
    pareto_mask,
)
from app.routing.search import (
    ROUND_OFF_RTOL,
    NegativeCycleError,
    NoRouteError,
    Path,
    TurnGraph,
    Weighting,
    reweight,
    shortest_path,
)

__all__ = [
    "ROUND_OFF_RTOL",
    "Candidate",
    "NegativeCycleError",
    "NoRouteError",
    "Path",
    "TurnGraph",
    "Weighting",
    "alternatives",
    "candidate_routes",
    "k_shortest_simple_paths",
    "overlap_length_m",
    "pareto_mask",
    "reweight",
    "shortest_path",
]

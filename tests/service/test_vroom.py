"""A fleet tool on our OSRM API: VROOM (pyvroom, unmodified) plans a delivery tour.

Issue 22 names vehicle-routing optimisers that read an OSRM ``/table`` matrix. VROOM's
OSRM router calls ``GET /table/v1/{profile}/...`` for its matrix (``car`` is its default
profile name, ours for the default vehicle) and ``GET /route/v1`` for the tour's
geometry; given a costs matrix of its own it optimises that instead of time. Expected
facts and their sources:

* VROOM's answer (its API documentation): each step's ``arrival`` is the sum of the
  matrix's durations along the tour so far (no service times here), in whole seconds;
  with geometry asked, ``distance`` is the sum of the tour's legs from ``/route/v1``, in
  whole metres, each leg the eco route the table's cell is;
* a single-vehicle tour that serves every job uses the same number of legs whichever
  order it takes, so adding one constant to every leg's cost (to make our energies,
  negative downhill, the non-negative integers VROOM takes) changes no tour's rank: the
  least-energy order is the least-cost order, which brute force over the 5! orders finds.
"""

from __future__ import annotations

import itertools

import httpx
import vroom  # pyvroom, a dev dependency

DEPOT = (1.4913, 42.4636)  # Sant Julià de Lòria (lon, lat), the README's origin
JOBS = [(1.5960, 42.5440), (1.5218, 42.5063), (1.5343, 42.5063), (1.5600, 42.5100),
        (1.5080, 42.5440)]  # fmt: skip
"""Encamp's hillside, Andorra la Vella, Escaldes, the Engolasters road, La Massana."""


def _table(server, annotations: str) -> dict:
    coords = ";".join(f"{lon},{lat}" for lon, lat in [DEPOT, *JOBS])
    r = httpx.get(f"{server.url}/table/v1/car/{coords}", params={"annotations": annotations},
                  timeout=120)  # fmt: skip
    assert r.status_code == 200, r.text
    return r.json()


def _problem(server=None) -> vroom.Input:
    kw = {"servers": {"car": server.url.removeprefix("http://")},
          "router": vroom._vroom.ROUTER.OSRM, "geometry": True} if server else {}  # fmt: skip
    problem = vroom.Input(**kw)

    def at(k: int, p) -> vroom.Location:  # by coordinates from our server, else by index
        return vroom.Location(coords=p) if server else vroom.Location(index=k, coords=p)

    problem.add_vehicle(vroom.Vehicle(1, start=at(0, DEPOT), end=at(0, DEPOT)))
    for k, p in enumerate(JOBS, start=1):
        problem.add_job(vroom.Job(k, location=at(k, p)))
    return problem


def test_vroom_plans_on_our_table_and_routes(andorra_server):
    """VROOM fetches its matrix from our /table/v1: its arrival times and distances are
    the sums of our table's cells along the tour it chose."""
    solution = _problem(andorra_server).solve(exploration_level=5, nb_threads=1)
    steps = solution.routes
    order = [0] + [int(i) for i in steps["id"].iloc[1:-1]] + [0]
    table = _table(andorra_server, "duration,distance")
    durations, distances = table["durations"], table["distances"]
    expected_s = expected_m = 0.0
    for (a, b), arrival, dist in zip(itertools.pairwise(order), steps["arrival"].iloc[1:],
                                     steps["distance"].iloc[1:], strict=True):  # fmt: skip
        expected_s += durations[a][b]
        expected_m += distances[a][b]
        assert abs(arrival - expected_s) <= len(order)  # VROOM rounds each cell to 1 s
        assert abs(dist - expected_m) <= len(order)  # and to 1 m
    assert sorted(order[1:-1]) == list(range(1, len(JOBS) + 1))


def test_vroom_finds_the_least_energy_tour_from_our_energies(andorra_server):
    """Our energies (kWh, in Wh, shifted to be non-negative) as VROOM's costs: its tour is
    the least-energy order of the five jobs, which brute force confirms."""
    table = _table(andorra_server, "duration,distance,energy")
    wh = [[round(1000 * e) for e in row] for row in table["energies"]]
    shift = -min(min(row) for row in wh)
    n = len(wh)
    costs = [[0 if a == b else wh[a][b] + shift for b in range(n)] for a in range(n)]
    durations = [[round(d) for d in row] for row in table["durations"]]
    problem = _problem()
    problem.set_durations_matrix("car", durations)
    problem.set_costs_matrix("car", costs)
    solution = problem.solve(exploration_level=5, nb_threads=1)
    order = [0] + [int(i) for i in solution.routes["id"].iloc[1:-1]] + [0]

    def tour_wh(tour):
        return sum(wh[a][b] for a, b in itertools.pairwise(tour))

    best = min(([0, *p, 0] for p in itertools.permutations(range(1, n))), key=tour_wh)
    assert tour_wh(order) == tour_wh(best)
    assert solution.summary.cost == tour_wh(order) + shift * n  # n legs in every tour
    by_time = min(([0, *p, 0] for p in itertools.permutations(range(1, n))),
                  key=lambda t: sum(durations[a][b] for a, b in itertools.pairwise(t)))  # fmt: skip
    assert tour_wh(best) <= tour_wh(by_time)  # the energy tour never costs more energy

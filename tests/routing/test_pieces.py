"""Many paths priced at once from shared pieces (app/routing/pieces.py) against the
sections every route is priced by (app/routing/sections.py).

Expected facts and their sources:

* uncut (no anchors), a path's pieces are its sections, synthesized in other batches:
  the same figures to the float round-off of a batch's time offsets (1e-6, as
  tests/routing/test_table.py finds for sections in another batch);
* cut at anchors, the figures differ only by the sampling of each piece's transitions
  on its own 0.1 s grid (the module docstring): within 1e-4 of the energy plus 100 J
  (0.03 Wh; measured at most 69 J, on a 3.7 MJ path with 10 cuts) and 1e-9 of
  the time, for every path and signal case below;
* a cut where the capped vehicle is off its wish is dropped: a laden Leaf (1000 kg, the
  payload maximum) under a 5 m/s² driver lags behind the wish out of its anchors;
* pieces are grouped exactly: given one hash for all, the grouping still tells every
  different piece apart; chunks sharing a store give the figures of one chunk.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import load_vehicle
from app.energy.climate import MAX_PAYLOAD_KG, with_conditions
from app.routing import pieces as P
from app.routing import table as T
from app.routing.evaluation import _traction
from app.routing.router import RegionRouter, RouteOptions
from app.routing.sections import PathSpec, SectionCache, evaluate_sections
from tests.routing.test_table import _points


@pytest.fixture(scope="module")
def setting(andorra):
    rr = RegionRouter(andorra)
    vehicle = load_vehicle("leaf-2013")
    options = RouteOptions(signals="expected", k=1)
    snaps = _points(rr, 13, 10)
    st = T.snapped_table(rr, rr.weights(vehicle, options), snaps, snaps)
    paths = T.resynthesize(rr, st, vehicle, options).paths
    return rr, vehicle, options, paths


def _sections(rr, paths, vehicle, options, red):
    """Each path's (energy J, duration s, limited s) from its sections, one by one."""
    out = []
    traction = _traction(vehicle, options)
    for k in range(paths.n):
        e = paths.edges[paths.ptr[k] : paths.ptr[k + 1]].tolist()
        spec = PathSpec(e, float(paths.start_offset_m[k]), float(paths.end_offset_m[k]))
        ((secs, _),) = evaluate_sections(rr.region, [spec], options.driver, vehicle, red=red,
                                         dt_s=options.dt_s, cache=SectionCache(),
                                         traction=traction)  # fmt: skip
        out.append((sum(s.energy_j for s in secs), sum(s.duration_s for s in secs),
                    sum(s.limited_s for s in secs)))  # fmt: skip
    return np.array(out)


def _figures(rr, paths, vehicle, options, red):
    return P.path_figures(rr.region, paths, options.driver, vehicle, red=red,
                          dt_s=options.dt_s, traction=_traction(vehicle, options))  # fmt: skip


@pytest.mark.parametrize("red", [True, False])
def test_uncut_pieces_are_the_sections(setting, monkeypatch, red):
    rr, vehicle, options, paths = setting
    monkeypatch.setattr(P, "ANCHOR_MARGIN_M", np.inf)  # no run is an anchor
    f = _figures(rr, paths, vehicle, options, red)
    assert f.cuts == 0
    ref = _sections(rr, paths, vehicle, options, red)
    np.testing.assert_allclose(f.energy_j, ref[:, 0], rtol=1e-6, atol=1.0)
    np.testing.assert_allclose(f.duration_s, ref[:, 1], rtol=1e-9)
    np.testing.assert_allclose(f.limited_s, ref[:, 2], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("red", [True, False])
def test_cut_pieces_are_the_sections_to_their_sampling(setting, red):
    rr, vehicle, options, paths = setting
    f = _figures(rr, paths, vehicle, options, red)
    assert f.cuts > 300 and f.dropped == 0  # 90 paths, most cut; the Leaf follows its wish
    ref = _sections(rr, paths, vehicle, options, red)
    assert np.all(np.abs(f.energy_j - ref[:, 0]) <= 1e-4 * np.abs(ref[:, 0]) + 100.0)
    np.testing.assert_allclose(f.duration_s, ref[:, 1], rtol=1e-9)


def test_a_cut_where_the_vehicle_is_off_its_wish_is_dropped(setting):
    rr, _, _, paths = setting
    vehicle = with_conditions(load_vehicle("leaf-2013"), payload_kg=MAX_PAYLOAD_KG)
    options = RouteOptions(signals="expected", k=1, max_accel_mps2=5.0)
    f = _figures(rr, paths, vehicle, options, False)
    assert f.dropped > 0
    ref = _sections(rr, paths, vehicle, options, False)
    assert np.all(np.abs(f.energy_j - ref[:, 0]) <= 1e-4 * np.abs(ref[:, 0]) + 100.0)
    np.testing.assert_allclose(f.duration_s, ref[:, 1], rtol=1e-9)
    np.testing.assert_allclose(f.limited_s, ref[:, 2], rtol=1e-6, atol=1e-6)


def test_chunks_sharing_a_store_give_one_chunks_figures(setting, monkeypatch):
    rr, vehicle, options, paths = setting
    whole = _figures(rr, paths, vehicle, options, False)
    monkeypatch.setattr(P, "CHUNK_EDGES", 300)  # a few paths a chunk
    store = P.PieceStore()
    chunked = P.path_figures(rr.region, paths, options.driver, vehicle, red=False,
                             dt_s=options.dt_s, traction=_traction(vehicle, options),
                             store=store)  # fmt: skip
    np.testing.assert_allclose(chunked.energy_j, whole.energy_j, rtol=1e-6, atol=1.0)
    np.testing.assert_allclose(chunked.duration_s, whole.duration_s, rtol=1e-9)
    # Found again in the store, not synthesized again: as many pieces as one chunk has.
    one = P.PieceStore()
    P.path_figures(rr.region, paths, options.driver, vehicle, red=False, dt_s=options.dt_s,
                   traction=_traction(vehicle, options), store=one)  # fmt: skip
    assert len(store) == len(one)


def test_grouping_is_exact_whatever_the_hash(setting, monkeypatch):
    """Every piece given one hash (the mixer made constant): the edge-by-edge check still
    never takes one piece for another, and the figures are right."""
    rr, vehicle, options, paths = setting
    real = P._distinct
    checked = {"instances": 0}

    def distinct(p, idx):
        rep, group = real(p, idx)
        by_group = {}
        for g, i in zip(group.tolist(), idx.tolist(), strict=True):
            row = (tuple(p.e[p.lo[i] : p.hi[i] + 1].tolist()), tuple(p.fields[i].tolist()))
            assert by_group.setdefault(g, row) == row  # a group is one piece
        checked["instances"] += idx.size
        return rep, group

    monkeypatch.setattr(P, "_mix", lambda x: np.zeros_like(x))
    monkeypatch.setattr(P, "_distinct", distinct)
    f = _figures(rr, paths, vehicle, options, False)
    assert checked["instances"] > 100
    ref = _sections(rr, paths, vehicle, options, False)
    assert np.all(np.abs(f.energy_j - ref[:, 0]) <= 1e-4 * np.abs(ref[:, 0]) + 100.0)

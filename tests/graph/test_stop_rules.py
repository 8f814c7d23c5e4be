"""Which approaches a stop or give-way sign binds (OSM tagging conventions).

Source: the OSM wiki's ``highway=stop`` / ``highway=give_way`` pages: a sign on
a junction node without ``direction`` applies to the minor road(s); with
``direction=forward|backward`` it applies along (or against) the way's
direction; ``stop=all`` is an all-way stop.
"""

from __future__ import annotations

from app.graph.build import STOP_GIVE_WAY, STOP_SIGNAL, STOP_STOP, _rank, _stop_applies

PRIMARY, RESIDENTIAL = _rank("primary"), _rank("residential")


def test_junction_sign_binds_the_minor_approach_only():
    ranks = (RESIDENTIAL, PRIMARY)
    assert _stop_applies({}, STOP_STOP, True, RESIDENTIAL, ranks, junction=True)
    assert not _stop_applies({}, STOP_STOP, True, PRIMARY, ranks, junction=True)
    assert not _stop_applies({}, STOP_GIVE_WAY, False, PRIMARY, ranks, junction=True)


def test_junction_of_equal_roads_binds_every_approach():
    ranks = (RESIDENTIAL, RESIDENTIAL)
    assert _stop_applies({}, STOP_STOP, True, RESIDENTIAL, ranks, junction=True)


def test_all_way_stop_and_directions():
    ranks = (RESIDENTIAL, PRIMARY)
    assert _stop_applies({"stop": "all"}, STOP_STOP, True, PRIMARY, ranks, junction=True)
    fwd = {"direction": "forward"}
    assert _stop_applies(fwd, STOP_STOP, True, PRIMARY, ranks, junction=True)
    assert not _stop_applies(fwd, STOP_STOP, False, RESIDENTIAL, ranks, junction=True)
    sig = {"traffic_signals:direction": "backward"}
    assert _stop_applies(sig, STOP_SIGNAL, False, PRIMARY, ranks, junction=False)
    assert not _stop_applies(sig, STOP_SIGNAL, True, PRIMARY, ranks, junction=False)


def test_mid_way_sign_binds_both_directions():
    ranks = (RESIDENTIAL, RESIDENTIAL)
    assert _stop_applies({}, STOP_STOP, True, RESIDENTIAL, ranks, junction=False)
    assert _stop_applies({}, STOP_STOP, False, RESIDENTIAL, ranks, junction=False)

"""maxspeed parsing: units, lists, implicit country values (OSM wiki "Key:maxspeed")."""

from __future__ import annotations

import pytest

from app.graph.speed import parse_maxspeed_kph


@pytest.mark.parametrize(
    ("value", "country", "kph"),
    [
        ("50", "", 50.0),
        ("30 mph", "", 30 * 1.609344),
        ("20 knots", "", 20 * 1.852),
        ("50;30", "", 40.0),  # a list: the mean, as osmnx aggregates lists
        ("FR:urban", "", 50.0),
        ("FR:rural", "", 80.0),
        ("DE:zone:30", "", 30.0),
        ("DE:zone30", "", 30.0),
        ("none", "DE", 130.0),
        ("walk", "", 6.0),
        ("signals", "", None),
        ("", "", None),
        (None, "", None),
    ],
)
def test_parse_maxspeed(value, country, kph):
    got = parse_maxspeed_kph(value, country)
    assert got == pytest.approx(kph) if kph is not None else got is None


def test_speed_sources(andorra, helsinki):
    # Andorra: maxspeed on a minority of ways (README); Helsinki: on nearly every way.
    a = andorra.summary()["speed_limit_source"]
    h = helsinki.summary()["speed_limit_source"]
    print("andorra", a, "helsinki", h)
    assert a["tagged"] < a["imputed"]
    assert h["tagged"] > 0.9 * (h["tagged"] + h["imputed"])

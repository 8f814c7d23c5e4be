"""Speed limits: maxspeed parsing (OSM wiki "Key:maxspeed"), legal defaults by country
(laws cited in app/graph/speed.py), and where each edge's limit comes from."""

from __future__ import annotations

import numpy as np
import pytest

from app.graph.speed import LEGAL_SOURCES, legal_default_kph, parse_maxspeed_kph, speed_context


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


LEGAL_COUNTRIES = ("DE", "AT", "FR", "ES", "IT", "RU", "FI", "GB", "US", "AD", "MC")


@pytest.mark.parametrize("cc", LEGAL_COUNTRIES)
def test_legal_table_has_urban_rural_and_a_source(cc):
    urban, rural = legal_default_kph(cc, "urban"), legal_default_kph(cc, "rural")
    assert urban is not None and rural is not None and 20 <= urban <= rural <= 100
    assert len(LEGAL_SOURCES[cc]) > 40  # a law or a page named, not a placeholder


@pytest.mark.parametrize(
    ("cc", "context", "kph"),
    [
        ("DE", "urban", 50), ("DE", "rural", 100), ("DE", "living_street", 7),  # StVO §3
        ("AT", "rural", 100), ("AT", "motorway", 130),  # StVO 1960 §20(2)
        ("FR", "rural", 80), ("FR", "rural_dual", 110),  # R413-2 (decree 2018-487)
        ("ES", "urban", 30), ("ES", "urban_multilane", 50),  # RD 970/2020
        ("IT", "rural", 90), ("RU", "urban", 60), ("RU", "motorway", 110),  # CdS 142; PDD
        ("FI", "rural", 80), ("GB", "urban", 30 * 1.609344), ("GB", "rural", 60 * 1.609344),
        ("US", "urban", 25 * 1.609344), ("AD", "ref:CG", 90), ("MC", "rural", 50),
        ("DE", "motorroad", 100),  # no own rule: falls back to the rural limit
    ],
)  # fmt: skip
def test_legal_defaults(cc, context, kph):
    assert legal_default_kph(cc, context) == pytest.approx(kph)
    assert legal_default_kph("XX", context) is None


def test_krems_untagged_roads_take_austrian_law(krems):
    """Krems (AT, never tuned on): no edge falls back to the regional mean; every untagged
    edge has the StVO 1960 §20(2) limit of its context (50 in town, 100 outside), but a
    roundabout's ring, which is driven at most at the design guide's 35 km/h
    (ROUNDABOUT_KPH)."""
    s = krems.summary()["speed_source"]
    print("krems", s)
    assert s["regional_mean"] == 0 and s["fallback_table"] == 0
    assert s["tag"] + s["rule_urban"] + s["rule_rural"] + s["rule_road_class"] == krems.n_road_edges
    src = np.asarray(krems.edge_speed_source)
    names = krems.meta["speed_source_names"]
    ring = np.asarray(krems.edge_roundabout)
    urban = (src == names.index("rule_urban")) & ~ring
    rural = (src == names.index("rule_rural")) & ~ring
    assert urban.sum() > 150 and rural.sum() > 5
    assert (krems.edge_speed_kph[urban] == 50).all() and (krems.edge_speed_kph[rural] == 100).all()
    assert ring.any() and (krems.edge_speed_kph[ring] <= 35).all()
    assert (krems.edge_speed_tagged == (src == names.index("tag"))).all()


def test_krems_urban_rural_call_against_context_tags(krems_spec):
    """The ways whose tags state the context (source:maxspeed=AT:urban/AT:rural: 209 graph
    edges) are called from buildings, land use and road class alone: right on >= 90 %
    (measured 95 %, benchmarks/bench_speed_rules.py)."""
    import app.graph.build as B
    from app.graph.urban import CONTEXT_KEYS, built_up_share, read_built_up, tagged_context

    edges = B.build_edges(krems_spec)
    data = B.read_drivable(krems_spec.osm_files)
    built = read_built_up(krems_spec.osm_files)
    share = built_up_share(built, [edges.lonlat(e) for e in range(len(edges))], 48.4)
    right = []
    for e, sh in enumerate(share):
        tags = data.ways[int(edges.osmid[e])][1]
        truth = tagged_context(tags)
        if truth is None:
            continue
        bare = {k: v for k, v in tags.items() if k not in CONTEXT_KEYS}
        context, _ = speed_context(bare, str(edges.highway[e]), float(sh), "AT")
        right.append(("urban" if context.startswith("urban") else "rural") == truth)
    print(f"krems: {len(right)} labelled edges, {np.mean(right):.2f} called right")
    assert len(right) > 150 and np.mean(right) >= 0.90


def test_moscow_is_a_city(moscow):
    """The Moscow extract (no maxspeed on any way) lies inside the city: >= 90 % of its
    edges take RU:urban 60 (PDD 10.2; ../shared/data/README.md)."""
    s = moscow.summary()["speed_source"]
    print("moscow", s)
    assert s["tag"] == 0
    assert (moscow.edge_speed_kph == 60).mean() >= 0.90


def test_country_without_table_falls_back_to_regional_mean(tmp_path):
    """Monaco's extract built as an unknown country (XX; without --country the builder
    would infer MC): untagged edges take the region's mean per highway type (or the
    fill-in table), and say so."""
    from app.graph import default_data_dir, load_region, region_from_files

    spec = region_from_files("monaco-xx", [default_data_dir() / "osm" / "monaco.osm.gz"], [], "XX")
    r = load_region(spec, cache_dir=tmp_path)
    s = r.summary()["speed_source"]
    print("monaco, no country", s)
    assert s["rule_urban"] == s["rule_rural"] == s["rule_road_class"] == 0
    assert (
        s["regional_mean"] > 0
        and s["tag"] + s["regional_mean"] + s["fallback_table"] == r.n_road_edges
    )

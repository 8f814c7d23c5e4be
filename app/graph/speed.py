"""Speed limits: parse OSM ``maxspeed`` values into km/h; legal defaults by country.

``maxspeed`` values osmnx's cleaner does not understand (implicit country values
``FR:urban``, ``DE:zone:30``, ``none``, ``walk``, knots) are resolved here first, so
osmnx sees plain numbers. Untagged roads take the legal limit of their country and
context (:data:`LEGAL_DEFAULT_KPH`, sources in :data:`LEGAL_SOURCES`); osmnx's
imputation by the region's mean per highway type is left for countries not listed.
"""

from __future__ import annotations

import re

import numpy as np

from app.graph.urban import RESIDENTIAL_HIGHWAYS, URBAN_MIN_SHARE, tagged_context

MPH_TO_KPH = 1.609344
KNOT_TO_KPH = 1.852

MPH = MPH_TO_KPH

LEGAL_DEFAULT_KPH: dict[str, dict[str, float]] = {
    "DE": {"urban": 50, "rural": 100, "rural_dual": 130, "motorway": 130, "living_street": 7},
    "AT": {"urban": 50, "rural": 100, "motorroad": 100, "motorway": 130, "living_street": 5},
    "CH": {"urban": 50, "rural": 80, "motorroad": 100, "motorway": 120, "living_street": 20},
    "FR": {"urban": 50, "rural": 80, "rural_dual": 110, "motorway": 130, "living_street": 20},
    "ES": {"urban": 30, "urban_multilane": 50, "rural": 90, "motorway": 120, "living_street": 20},
    "IT": {"urban": 50, "rural": 90, "rural_dual": 110, "motorway": 130},
    "RU": {"urban": 60, "rural": 90, "motorway": 110, "living_street": 20},
    "FI": {"urban": 50, "rural": 80, "living_street": 20},
    "GB": {"urban": 30 * MPH, "rural": 60 * MPH, "rural_dual": 70 * MPH, "motorway": 70 * MPH},
    "US": {"urban": 25 * MPH, "rural": 55 * MPH, "rural_dual": 65 * MPH, "motorway": 65 * MPH},
    "AD": {"urban": 50, "rural": 60, "ref:CG": 90, "ref:CS": 60, "motorway": 120,
           "living_street": 20},
    "MC": {"urban": 50, "rural": 50, "living_street": 50},
}  # fmt: skip
"""Legal speed limits (km/h) where no sign says otherwise, per country and road context:
``urban`` inside a built-up area, ``rural`` outside, ``rural_dual`` outside on a dual
carriageway, ``urban_multilane`` inside on a road with two or more lanes each way,
``motorroad`` on an expressway (``motorroad=yes``), ``motorway`` on motorways and their
links, ``living_street``, and ``ref:XX`` outside on roads whose ``ref`` starts with XX.
A missing key falls back to ``urban``/``rural``. Sources: :data:`LEGAL_SOURCES`."""

_WIKI = "OSM wiki 'Default speed limits', revision 2607051 (2023-10-21)"
LEGAL_SOURCES: dict[str, str] = {
    "DE": "StVO §3(3) (50 innerorts, 100 ausserorts; no limit on motorways and on roads with "
    "separated carriageways: the advisory 130 of the Autobahn-Richtgeschwindigkeits-"
    "Verordnung); living street (Zeichen 325.1): walking pace, 4-7 km/h in court rulings",
    "AT": "StVO 1960 §20(2) (50 Ortsgebiet, 100 Freiland, 130 Autobahn; Autostrasse 100); "
    "Wohnstrasse §76b: walking pace",
    "CH": "VRV Art. 4a (50 innerorts, 80 ausserorts, 100 Autostrassen, 120 Autobahnen); "
    "Begegnungszone 20 (Signalisationsverordnung Art. 22b)",
    "FR": "Code de la route R413-2 and R413-3 (50 en agglomération, 80 hors agglomération since "
    "decree 2018-487, 110 on roads with separated carriageways, 130 motorways); zone de "
    "rencontre 20 (R110-2)",
    "ES": "Reglamento General de Circulación arts. 48 and 50 as amended by RD 970/2020 (urban: "
    "30 with one lane each way, 50 with two or more, 20 single-level streets; 90 other "
    "roads, 120 motorways)",
    "IT": "Codice della Strada art. 142 (50 urban, 90 extra-urban secondary, 110 extra-urban "
    "main (dual carriageway), 130 autostrade)",
    "RU": "Road Traffic Rules of the Russian Federation (PDD) 10.2 (60 in settlements, 20 in "
    "living zones) and 10.3 (90 outside, 110 motorways)",
    "FI": "Tieliikennelaki 729/2018 §9 (general limits 50 in built-up areas, 80 elsewhere, "
    "motorways included unless signed; living street 20)",
    "GB": "Road Traffic Regulation Act 1984 ss. 81-82 (30 mph on restricted roads, i.e. with "
    "street lighting); 70, 60 and 50 mph (Temporary Speed Limit) (Continuation) Order 1978 "
    "(national limit 60 mph single, 70 mph dual carriageways and motorways)",
    "US": "no national default: state law; the California Vehicle Code is taken as typical "
    "(§22352: 25 mph in business and residence districts; §22349: 55 mph on two-lane "
    "undivided highways, 65 mph elsewhere)",
    "AD": f"Codi de circulació d'Andorra as summarised by the {_WIKI} (50 urban, 90 on "
    "carreteres generals CG, 60 on carreteres secundàries CS and other rural roads, 20 "
    "living streets)",
    "MC": f"Code de la route monégasque (Ordonnance Souveraine n° 1.691 of 1957) as summarised "
    f"by the {_WIKI}: 50 everywhere in the Principality",
}
"""Where each country's :data:`LEGAL_DEFAULT_KPH` come from (cross-checked with the
OSM wiki 'Default speed limits' table, revision 2607051)."""


def legal_default_kph(country: str, context: str) -> float | None:
    """The legal limit (km/h) of ``country`` in ``context`` (a :data:`LEGAL_DEFAULT_KPH`
    key), falling back to its ``urban``/``rural`` value; None for an unlisted country."""
    table = LEGAL_DEFAULT_KPH.get(country.upper())
    if table is None:
        return None
    if context in table:
        return float(table[context])
    base = "urban" if context.startswith("urban") or context == "living_street" else "rural"
    return float(table[base])


# Implicit maxspeed values ("CC:key"), by country: the legal table's contexts under the
# names OSM uses (OSM wiki "Key:maxspeed"), then a generic fallback for other keys.
_IMPLICIT_KPH: dict[str, dict[str, float]] = {
    "": {  # fallback for countries not listed
        "urban": 50,
        "rural": 90,
        "trunk": 100,
        "motorway": 120,
        "living_street": 20,
        "walk": 6,
        "school": 30,
        "bicycle_road": 30,
        "nsl_single": 96.56,
        "nsl_dual": 112.65,
    },
    **{
        cc: {
            "urban": t["urban"],
            "rural": t["rural"],
            "motorway": t.get("motorway", t["rural"]),
            "trunk": t.get("rural_dual", t.get("motorroad", t["rural"])),
            "living_street": t.get("living_street", t["urban"]),
            **({"nsl_single": t["rural"], "nsl_dual": t["rural_dual"]} if cc == "GB" else {}),
        }
        for cc, t in LEGAL_DEFAULT_KPH.items()
    },
}
# Hand-written because no library covers implicit values; "none" (no limit,
# e.g. German motorways) is read as the country's motorway advisory speed.

# Fill-in speeds (km/h) by highway type for regions of a country without a legal table,
# used only for types of which no edge in the region carries a limit (otherwise osmnx
# imputes the region's own mean).
DEFAULT_HWY_KPH: dict[str, float] = {
    "motorway": 120,
    "motorway_link": 60,
    "trunk": 90,
    "trunk_link": 50,
    "primary": 70,
    "primary_link": 50,
    "secondary": 60,
    "secondary_link": 50,
    "tertiary": 50,
    "tertiary_link": 40,
    "unclassified": 50,
    "residential": 30,
    "living_street": 20,
    "road": 50,
    "busway": 50,
    "service": 20,
}
DEFAULT_FALLBACK_KPH = 50.0

_NUM = re.compile(r"^(\d+(?:[.,]\d+)?)\s*(km/h|kmh|kph|km|mph|knots|kn)?$")
_IMPLICIT = re.compile(r"^([a-z]{2}):([a-z_]+?)(?::?(\d+))?$")


def parse_maxspeed_kph(value: object, country: str = "") -> float | None:
    """A ``maxspeed`` tag value as km/h, or None when it states no number.

    Parameters
    ----------
    value
        Raw tag value: ``"50"``, ``"30 mph"``, ``"50;30"`` (a list: the mean, as
        osmnx aggregates lists), ``"FR:urban"``, ``"DE:zone:30"``, ``"none"``, ``"walk"``.
    country
        ISO code of the region, for ``none``/``walk``/``urban`` without a prefix.

    Returns
    -------
    speed_kph
        The limit in km/h, or None for missing, ``signals``, ``variable`` and unknown values.
    """
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return None
    if isinstance(value, list | tuple):
        parts = [parse_maxspeed_kph(v, country) for v in value]
    else:
        text = str(value).strip().lower()
        if not text:
            return None
        if ";" in text:
            parts = [parse_maxspeed_kph(v, country) for v in text.split(";")]
        else:
            return _parse_one(text, country.upper())
    nums = [p for p in parts if p is not None]
    return float(np.mean(nums)) if nums else None


def _parse_one(text: str, country: str) -> float | None:
    m = _NUM.match(text)
    if m:
        speed = float(m.group(1).replace(",", "."))
        unit = m.group(2) or "km/h"
        if unit == "mph":
            speed *= MPH_TO_KPH
        elif unit in ("knots", "kn"):
            speed *= KNOT_TO_KPH
        return speed if speed > 0 else None
    if text in ("none", "walk", "urban", "rural", "motorway", "living_street"):
        key = "motorway" if text == "none" else text
        return _implicit(country, key)
    m = _IMPLICIT.match(text)
    if m:
        cc, key, number = m.group(1).upper(), m.group(2), m.group(3)
        if key.startswith("zone") and number:  # DE:zone:30, DE:zone30, FR:zone30
            return float(number)
        m2 = re.match(r"zone(\d+)$", key)
        if m2:
            return float(m2.group(1))
        return _implicit(cc, key)
    return None


def _implicit(country: str, key: str) -> float | None:
    table = _IMPLICIT_KPH.get(country, {})
    speed = table.get(key, _IMPLICIT_KPH[""].get(key))
    return None if speed is None else float(speed)


SPEED_TAG, SPEED_URBAN, SPEED_RURAL, SPEED_ROAD_CLASS, SPEED_REGION_MEAN, SPEED_TABLE = range(6)
SPEED_SOURCE_NAMES = (
    "tag", "rule_urban", "rule_rural", "rule_road_class", "regional_mean", "fallback_table",
)  # fmt: skip
"""Where each edge's speed limit comes from (``edge_speed_source``): its own tags; the
country's legal default inside / outside a built-up area, or for its road class
(motorway, expressway, living street) wherever it lies; and, for a country without a
legal table, the region's mean of tagged edges of its highway type or the fill-in table."""


def speed_context(
    tags: dict[str, str], highway: str, urban_share: float, country: str
) -> tuple[str, int]:
    """The :data:`LEGAL_DEFAULT_KPH` context of an untagged road (its way's ``tags``, its
    ``highway`` and the share of it in a built-up area), and the speed source code
    that names it (:data:`SPEED_SOURCE_NAMES`)."""
    if highway in ("motorway", "motorway_link"):
        return "motorway", SPEED_ROAD_CLASS
    if highway == "living_street":
        return "living_street", SPEED_ROAD_CLASS
    if tags.get("motorroad") == "yes" or tags.get("expressway") == "yes":
        return "motorroad", SPEED_ROAD_CLASS
    context = tagged_context(tags)
    if context is None:
        urban = urban_share >= URBAN_MIN_SHARE or highway in RESIDENTIAL_HIGHWAYS
        context = "urban" if urban else "rural"
    oneway = tags.get("oneway") in ("yes", "true", "1", "-1")
    ring = tags.get("junction") in ("roundabout", "circular")
    if context == "urban":
        try:
            lanes = int(tags.get("lanes", "0"))
        except ValueError:
            lanes = 0
        multi = lanes >= (2 if oneway else 4)
        return ("urban_multilane" if multi else "urban"), SPEED_URBAN
    prefix = re.match(r"[A-Za-z]*", tags.get("ref", "")).group(0).upper()
    if prefix and f"ref:{prefix}" in LEGAL_DEFAULT_KPH.get(country.upper(), {}):
        return f"ref:{prefix}", SPEED_RURAL
    dual = tags.get("dual_carriageway") == "yes" or (
        oneway and not ring and highway in ("trunk", "primary")
    )
    return ("rural_dual" if dual else "rural"), SPEED_RURAL

"""Speed limits: parse OSM ``maxspeed`` values into km/h.

osmnx's ``add_edge_speeds`` does the imputation by highway type, but its
``maxspeed`` cleaner only understands numbers and mph; implicit country values
(``FR:urban``, ``DE:zone:30``), ``none``, ``walk`` and knots are resolved here
first, so osmnx sees plain numbers.
"""

from __future__ import annotations

import re

import numpy as np

MPH_TO_KPH = 1.609344
KNOT_TO_KPH = 1.852

# Implicit limits by country (km/h), from the OSM wiki "Default speed limits" page.
# Keys are the suffixes of "CC:key" maxspeed values.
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
    "AD": {"urban": 50, "rural": 90, "motorway": 90},
    "MC": {"urban": 50, "rural": 50},
    "FR": {"urban": 50, "rural": 80, "trunk": 110, "motorway": 130, "living_street": 20},
    "ES": {"urban": 50, "rural": 90, "trunk": 100, "motorway": 120, "living_street": 20},
    "IT": {"urban": 50, "rural": 90, "trunk": 110, "motorway": 130},
    "DE": {"urban": 50, "rural": 100, "motorway": 130, "living_street": 7, "trunk": 100},
    "AT": {"urban": 50, "rural": 100, "motorway": 130, "living_street": 5},
    "CH": {"urban": 50, "rural": 80, "trunk": 100, "motorway": 120, "living_street": 20},
    "FI": {"urban": 50, "rural": 80, "motorway": 120, "living_street": 20},
    "GB": {
        "urban": 48.28,
        "rural": 96.56,
        "nsl_single": 96.56,
        "nsl_dual": 112.65,
        "motorway": 112.65,
    },
}
# Hand-written because no library covers implicit values; "none" (no limit,
# e.g. German motorways) is read as the country's motorway advisory speed.

# Fill-in speeds (km/h) by highway type, used only for types of which no edge
# in the region carries a limit (otherwise osmnx imputes the region's own mean).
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

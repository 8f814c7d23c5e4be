"""Service settings, read from the command line or ``ECOROUTE_*`` environment variables."""

from __future__ import annotations

import os
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Settings:
    """What the service loads at start-up.

    Attributes
    ----------
    regions
        Names of the regions to load (``ECOROUTE_REGIONS``, comma-separated).
    """

    regions: tuple[str, ...] = field(default_factory=tuple)

    @classmethod
    def from_env(cls) -> Settings:
        raw = os.environ.get("ECOROUTE_REGIONS", "")
        regions = tuple(r.strip() for r in raw.split(",") if r.strip())
        return cls(regions=regions)

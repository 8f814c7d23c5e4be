"""Service settings, read from the command line or ``ECOROUTE_*`` environment variables."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Settings:
    """What the service loads at start-up.

    Attributes
    ----------
    regions
        Names of the regions to load (``ECOROUTE_REGIONS``, comma-separated).
    data_dir
        OSM/DEM data folder (``ECOROUTE_DATA_DIR``; None: ``app.graph.default_data_dir()``).
    cache_dir
        Built-graph cache (``ECOROUTE_CACHE_DIR``; None: ``<project>/graph_cache``).
    regions_file
        YAML file of custom regions (``ECOROUTE_REGIONS_FILE``).
    """

    regions: tuple[str, ...] = field(default_factory=tuple)
    data_dir: Path | None = None
    cache_dir: Path | None = None
    regions_file: Path | None = None

    @classmethod
    def from_env(cls) -> Settings:
        raw = os.environ.get("ECOROUTE_REGIONS", "")
        regions = tuple(r.strip() for r in raw.split(",") if r.strip())

        def _path(var: str) -> Path | None:
            val = os.environ.get(var)
            return Path(val).expanduser() if val else None

        return cls(
            regions=regions,
            data_dir=_path("ECOROUTE_DATA_DIR"),
            cache_dir=_path("ECOROUTE_CACHE_DIR"),
            regions_file=_path("ECOROUTE_REGIONS_FILE"),
        )

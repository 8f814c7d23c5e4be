"""docker/compose.yaml names its image unambiguously (issue 21, item 4): the image is
built by the compose file itself and never pulled, so no compose version goes to a
registry for it; the replicas mount the cache read-only (test_read_only_cache.py shows
that this serves everything)."""

from __future__ import annotations

from pathlib import Path

import yaml

COMPOSE = Path(__file__).resolve().parents[2] / "docker" / "compose.yaml"


def test_the_ecoroute_image_is_built_here_and_never_pulled():
    services = yaml.safe_load(COMPOSE.read_text())["services"]
    ours = {
        name: s for name, s in services.items() if str(s.get("image", "")).startswith("ecoroute")
    }
    assert ours, "no service runs the ecoroute image"
    builders = [s for s in ours.values() if "build" in s]
    assert builders and all(s["pull_policy"] == "build" for s in builders)
    assert all(s.get("pull_policy") in ("build", "never") for s in ours.values())
    assert len({s["image"] for s in ours.values()}) == 1
    assert not str(next(iter(ours.values()))["image"]).endswith(":latest")
    assert "cache:/var/cache/ecoroute:ro" in services["api"]["volumes"]

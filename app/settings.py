"""Service settings: ``ECOROUTE_*`` environment variables, a settings file, the command line.

Precedence, highest first: the values passed to :class:`Settings` (the command line),
the environment, the settings file named by ``ECOROUTE_SETTINGS_FILE`` (YAML or TOML by
its extension: the same names as the fields, e.g. ``max_concurrency: 4``), the defaults.
Unknown names in the file are an error, so a misspelt option is not silently dropped.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, field_validator
from pydantic_settings import (
    BaseSettings,
    NoDecode,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
    TomlConfigSettingsSource,
    YamlConfigSettingsSource,
)

SETTINGS_FILE_VAR = "ECOROUTE_SETTINGS_FILE"
MIB = 1 << 20


class Settings(BaseSettings):
    """What the service loads at start-up and the limits it enforces per request."""

    model_config = SettingsConfigDict(env_prefix="ECOROUTE_", frozen=True, extra="forbid")

    regions: Annotated[tuple[str, ...], NoDecode] = Field(
        default=(), description="regions to load (ECOROUTE_REGIONS, comma-separated)"
    )
    data_dir: Path | None = Field(default=None, description="OSM/DEM data folder")
    cache_dir: Path | None = Field(
        default=None, description="built-graph cache (default <project>/graph_cache)"
    )
    regions_file: Path | None = Field(default=None, description="YAML file of custom regions")

    host: str = Field(default="127.0.0.1", description="interface `ecoroute serve` binds")
    port: int = Field(default=8000, ge=0, le=65535, description="TCP port")
    workers: int = Field(default=1, ge=1, le=64, description="server processes")
    log_level: str = Field(default="info", description="log level (debug, info, warning)")
    access_log: bool = Field(default=True, description="one JSON line per request")
    keep_alive_s: float = Field(
        default=75.0,
        gt=0,
        le=3600,
        description="idle keep-alive connections are closed after this, s (longer than "
        "the clients' pools keep theirs: httpx 5 s, nginx 60 s, so none sends on a "
        "connection the server is closing)",
    )

    max_body_bytes: int = Field(
        default=16 * MIB, ge=1024, description="largest request body, bytes (larger: 413)"
    )
    max_response_bytes: int = Field(
        default=32 * MIB, ge=1024, description="largest response body, bytes (larger: 422)"
    )
    request_timeout_s: float = Field(
        default=30.0, gt=0, le=3600, description="time budget of one request, s (over: 504)"
    )
    max_concurrency: int = Field(
        default=8, ge=1, le=1024, description="requests computed at once per worker process"
    )
    max_queue: int = Field(
        default=64, ge=0, le=65536, description="requests waiting for a slot (more: 503)"
    )
    queue_timeout_s: float = Field(
        default=30.0,
        ge=0,
        le=3600,
        description="longest wait for a slot, s (then 503; never past the request's budget)",
    )
    retry_after_s: int = Field(default=1, ge=0, le=3600, description="Retry-After of a 503, s")
    cors_origins: Annotated[tuple[str, ...], NoDecode] = Field(
        default=("*",), description="origins allowed by CORS (comma-separated; empty: CORS off)"
    )
    warm: bool = Field(
        default=True,
        description="compute each region's default weight set at start (GET /ready waits)",
    )
    max_edge_features: int = Field(
        default=5000, ge=1, le=1_000_000, description="most features per GET /edges"
    )

    @field_validator("regions", "cors_origins", mode="before")
    @classmethod
    def _split_commas(cls, value: Any) -> Any:
        if isinstance(value, str):
            return tuple(v.strip() for v in value.split(",") if v.strip())
        return value

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        sources: list[PydanticBaseSettingsSource] = [init_settings, env_settings]
        path = os.environ.get(SETTINGS_FILE_VAR)
        if path:
            file = Path(path).expanduser()
            if not file.is_file():
                msg = f"{SETTINGS_FILE_VAR}={path}: no such file"
                raise FileNotFoundError(msg)
            if file.suffix == ".toml":
                sources.append(TomlConfigSettingsSource(settings_cls, toml_file=file))
            else:
                sources.append(YamlConfigSettingsSource(settings_cls, yaml_file=file))
        return tuple(sources)

    @classmethod
    def from_env(cls) -> Settings:
        """The environment's (and settings file's) settings."""
        return cls()

    def public(self) -> dict[str, Any]:
        """The effective settings as JSON values (logged at start)."""
        return self.model_dump(mode="json")

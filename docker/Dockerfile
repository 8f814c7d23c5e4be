# ecoroute service image (docs/deploy.md). Build from the project root:
#   docker build -f docker/Dockerfile -t ecoroute .
# Run one container (it builds its regions into the cache volume on first start):
#   docker run -p 8000:8000 -v /path/to/data:/data:ro -v ecoroute-cache:/var/cache/ecoroute \
#     -e ECOROUTE_REGIONS=andorra ecoroute
# Two replicas behind nginx on a read-only cache: docker/compose.yaml.

# ---- build stage: a wheel and its dependencies, compiled where needed
FROM python:3.11-slim AS build
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY app ./app
RUN python -m venv /opt/ecoroute \
 && /opt/ecoroute/bin/pip install --upgrade pip \
 && /opt/ecoroute/bin/pip install .

# ---- runtime stage: the virtual environment only, run as an unprivileged user
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 \
    PATH=/opt/ecoroute/bin:$PATH \
    ECOROUTE_HOST=0.0.0.0 ECOROUTE_PORT=8000 \
    ECOROUTE_DATA_DIR=/data ECOROUTE_CACHE_DIR=/var/cache/ecoroute \
    ECOROUTE_REGIONS=andorra
COPY --from=build /opt/ecoroute /opt/ecoroute
COPY docker/entrypoint.sh /usr/local/bin/ecoroute-entrypoint
# The cache is a fixed path outside site-packages, so the volume mounted there keeps it.
RUN useradd --system --uid 10001 --home-dir /var/cache/ecoroute --shell /usr/sbin/nologin ecoroute \
 && mkdir -p /var/cache/ecoroute /data \
 && chown ecoroute:ecoroute /var/cache/ecoroute \
 && chmod 0755 /usr/local/bin/ecoroute-entrypoint
USER ecoroute
WORKDIR /var/cache/ecoroute
VOLUME ["/var/cache/ecoroute"]
EXPOSE 8000
# /ready: regions loaded and weights warm (a build on first start can take minutes).
HEALTHCHECK --interval=15s --timeout=5s --start-period=300s --retries=3 \
  CMD ["ecoroute-entrypoint", "healthcheck"]
ENTRYPOINT ["ecoroute-entrypoint"]
CMD ["serve"]

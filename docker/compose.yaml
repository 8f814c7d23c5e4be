# Two ecoroute replicas behind nginx, sharing one read-only graph cache (docs/deploy.md).
#   docker compose -f docker/compose.yaml up --build
# The one-shot "build" service writes the cache volume first; the replicas only read it.
# ECOROUTE_DATA: the folder of OSM extracts and SRTM tiles (default ../../shared/data).

x-ecoroute: &ecoroute
  # Built here by the "build" service (pull_policy: build), never pulled from a registry:
  # no registry image has this name.
  image: ecoroute:local
  environment: &env
    ECOROUTE_REGIONS: ${ECOROUTE_REGIONS:-andorra}
    ECOROUTE_DATA_DIR: /data

services:
  build:
    <<: *ecoroute
    build:
      context: ..
      dockerfile: docker/Dockerfile
    pull_policy: build
    command: ["build"]
    volumes:
      - cache:/var/cache/ecoroute
      - ${ECOROUTE_DATA:-../../shared/data}:/data:ro

  api:
    <<: *ecoroute
    pull_policy: never  # the image the build service made
    command: ["serve"]
    environment:
      <<: *env
      ECOROUTE_BUILD_ON_START: "false"
      ECOROUTE_WORKERS: ${ECOROUTE_WORKERS:-2}
    volumes:
      - cache:/var/cache/ecoroute:ro
      - ${ECOROUTE_DATA:-../../shared/data}:/data:ro
    deploy:
      replicas: 2
    read_only: true
    tmpfs:
      - /tmp
    depends_on:
      build:
        condition: service_completed_successfully
    restart: unless-stopped

  nginx:
    image: nginx:1.27
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "${ECOROUTE_PORT:-8000}:80"
    depends_on:
      api:
        condition: service_healthy
    restart: unless-stopped

volumes:
  cache:

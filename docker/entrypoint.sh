#!/bin/sh
# The image's entrypoint (docker/Dockerfile); also run by the test suite outside a
# container (tests/service/test_deploy.py). Settings come from ECOROUTE_* variables.
#
#   serve        build missing regions (unless ECOROUTE_BUILD_ON_START=false), then serve
#   build        build every region of ECOROUTE_REGIONS into ECOROUTE_CACHE_DIR and exit
#   healthcheck  exit 0 when GET /ready answers 200 (the HEALTHCHECK of the image)
#   anything else is run as a command
set -eu

regions() {
    echo "${ECOROUTE_REGIONS:-}" | tr ',' ' '
}

build() {
    for region in $(regions); do
        ecoroute build "$region"
    done
}

case "${1:-serve}" in
serve)
    if [ "${ECOROUTE_BUILD_ON_START:-true}" = "true" ]; then
        build
    fi
    exec ecoroute serve
    ;;
build)
    build
    ;;
healthcheck)
    exec python - <<PY
import os, sys, urllib.request
url = "http://127.0.0.1:%s/ready" % os.environ.get("ECOROUTE_PORT", "8000")
try:
    sys.exit(0 if urllib.request.urlopen(url, timeout=4).status == 200 else 1)
except Exception as exc:
    print(exc, file=sys.stderr)
    sys.exit(1)
PY
    ;;
*)
    exec "$@"
    ;;
esac

#!/bin/sh
# Install Debian's nginx when it is missing, for the deployment test (nginx in front of
# two local replicas: tests/service/test_deploy.py). Needs root and apt-get, as in CI;
# elsewhere it says so and the test skips. The package's service is not started
# (policy-rc.d): the test runs its own nginx on a free port.
set -eu
if command -v nginx >/dev/null 2>&1 || [ -x /usr/sbin/nginx ]; then
    exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "ensure-nginx: nginx is missing and cannot be installed here (needs root and apt-get)" >&2
    exit 0
fi
echo "ensure-nginx: nginx is missing; installing the Debian package nginx-light with" \
     "apt-get as root (its service is not started): the deployment test runs two replicas" \
     "behind it (tests/service/test_deploy.py)" >&2
policy=/usr/sbin/policy-rc.d
made_policy=no
if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\nexit 101\n' > "$policy" && chmod 0755 "$policy" && made_policy=yes
fi
trap '[ "$made_policy" = yes ] && rm -f "$policy"' EXIT
apt-get update -qq >/dev/null
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends nginx-light >/dev/null

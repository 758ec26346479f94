#!/bin/bash
# The container's entrypoint (installed as /usr/local/bin/hotfire-entrypoint): runs hotfired with
#   1. the container's defaults: --listen=0.0.0.0:50051 --metrics_listen=0.0.0.0:9464
#      --tenants=/etc/hotfire/tenants/tenants.json
#   2. then one flag for each environment variable HOTFIRE_<FLAG>=<value>: the flag's name in
#      capitals (HOTFIRE_MAX_SESSIONS=300 is --max_sessions=300, HOTFIRE_LOG_LEVEL=debug is
#      --log_level=debug), except HOTFIRE_TOKEN (the CLI's token) and HOTFIRE_HEALTHCHECK_* (the
#      health check's settings, healthcheck.sh)
#   3. then the container's arguments (the CMD): `--flagfile=...` or any flag.
# A later flag wins over an earlier one (Abseil's parser), so arguments beat the environment and
# both beat the defaults. A variable that names no flag stops hotfired with exit 2, as a misspelt
# flag does (with the nearest flag suggested): configuration mistakes fail at start, not at the first firing.
# hotfired replaces this shell (exec), so it is PID 1 and gets podman/docker stop's SIGTERM.
# HOTFIRED_BINARY (not a flag: no HOTFIRE_ prefix) names another hotfired; the tests use it.
set -euo pipefail

args=(--listen=0.0.0.0:50051 --metrics_listen=0.0.0.0:9464 --tenants=/etc/hotfire/tenants/tenants.json)
while IFS= read -r name; do
  case "$name" in
    HOTFIRE_TOKEN | HOTFIRE_HEALTHCHECK_*) continue ;;
  esac
  flag="${name#HOTFIRE_}"
  args+=("--${flag,,}=${!name}")
done < <(compgen -e | grep -E '^HOTFIRE_[A-Z0-9_]+$' | LC_ALL=C sort)

exec "${HOTFIRED_BINARY:-/usr/bin/hotfired}" "${args[@]}" "$@"

#!/bin/bash
# The image's HEALTHCHECK (installed as /usr/local/bin/hotfire-healthcheck): asks hotfired's
# grpc.health.v1 for `hotfire.liveness` through hotfire-health-probe.
#   address: HOTFIRE_HEALTHCHECK_ADDR if set, else the port of HOTFIRE_LISTEN (the entrypoint's
#            variable for --listen) on 127.0.0.1, else 127.0.0.1:50051. A --listen given as an
#            argument instead is not seen here: set HOTFIRE_HEALTHCHECK_ADDR then.
#   TLS:     HOTFIRE_HEALTHCHECK_TLS_CA (and _TLS_CERT, _TLS_KEY when hotfired requires client
#            certificates, _TLS_SERVER_NAME when the certificate does not name 127.0.0.1).
#   probe:   HOTFIRE_HEALTHCHECK_PROBE names another hotfire-health-probe (the tests use it).
# Exit 0 healthy, 1 otherwise: the probe's 2 (unreachable) becomes 1, since Docker reserves 2.
set -uo pipefail

addr="${HOTFIRE_HEALTHCHECK_ADDR:-}"
if [[ -z $addr ]]; then
  listen="${HOTFIRE_LISTEN:-0.0.0.0:50051}"
  addr="127.0.0.1:${listen##*:}"
fi
args=(--addr "$addr" --service hotfire.liveness --timeout_s "${HOTFIRE_HEALTHCHECK_TIMEOUT_S:-3}")
[[ -n ${HOTFIRE_HEALTHCHECK_TLS_CA:-} ]] && args+=(--tls_ca "$HOTFIRE_HEALTHCHECK_TLS_CA")
[[ -n ${HOTFIRE_HEALTHCHECK_TLS_CERT:-} ]] && args+=(--tls_cert "$HOTFIRE_HEALTHCHECK_TLS_CERT")
[[ -n ${HOTFIRE_HEALTHCHECK_TLS_KEY:-} ]] && args+=(--tls_key "$HOTFIRE_HEALTHCHECK_TLS_KEY")
[[ -n ${HOTFIRE_HEALTHCHECK_TLS_SERVER_NAME:-} ]] && args+=(--tls_server_name "$HOTFIRE_HEALTHCHECK_TLS_SERVER_NAME")

"${HOTFIRE_HEALTHCHECK_PROBE:-/usr/bin/hotfire-health-probe}" "${args[@]}" && exit 0
exit 1

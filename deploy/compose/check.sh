#!/usr/bin/env bash
# Runs what of deploy/compose.yaml can be run on a machine without a Docker engine or a registry
# (docs/compose.md says what it shows and what it cannot):
#
#   1. builds the Prometheus image from deploy/prometheus/Containerfile (buildah, vfs storage),
#      unless it is there already (--rebuild forces it);
#   2. starts the host's hotfired (from the build folder) with compose.yaml's own flags, only the
#      listen addresses and the tenants path rewritten, runs that Prometheus image on the host
#      network with prometheus.compose.yml's target rewritten to hotfired's metrics port, and
#      checks through Prometheus' HTTP API that it scrapes hotfired (/api/v1/targets: up), loads
#      Hotfire's rules (/api/v1/rules) and holds hotfired's series (/api/v1/query);
#   3. if the Hotfire image (localhost/hotfire:0.1.0) exists: `podman-compose up` of hotfired,
#      the dashboard and Prometheus on a compose network (Grafana cannot be pulled here), and
#      checks the health check, the dashboard's page, and Prometheus scraping hotfired:9464 by its
#      service name; then stops it (with a stop timeout: podman-compose's default is 1 s).
#
# Usage: deploy/compose/check.sh [--rebuild] [--skip-compose]
#   HOTFIRE_BUILD_DIR  build folder with server/hotfired (default: <repo>/build)
#   HOTFIRE_IMAGE      the Hotfire image for step 3 (default: compose.yaml's, localhost/hotfire:0.1.0);
#                      passed on to podman-compose, which substitutes it in compose.yaml
# Exit 0: every step run passed (a skipped step says so and why); 1: a check failed.
set -euo pipefail

repo="$(cd "$(dirname "$0")/../.." && pwd)"
build="${HOTFIRE_BUILD_DIR:-$repo/build}"
py=/usr/bin/python3
rebuild=0
skip_compose=0
for arg in "$@"; do
  case "$arg" in
    --rebuild) rebuild=1 ;;
    --skip-compose) skip_compose=1 ;;
    *) echo "check.sh: unknown argument $arg (--rebuild, --skip-compose)" >&2; exit 2 ;;
  esac
done

# What it needs beyond the test command's packages (from Debian's archive; root).
needed=()
for p in buildah podman runc podman-compose golang-github-containernetworking-plugin-dnsname; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || needed+=("$p")
done
if ((${#needed[@]})); then
  echo "check.sh: installing ${needed[*]}" >&2
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${needed[@]}" >/dev/null
fi

# The issue's recipe for running containers here (vfs storage, runc, cgroupfs, explicit ulimits).
podman_global=(--storage-driver vfs --runtime /usr/sbin/runc --cgroup-manager cgroupfs)
run_limits=(--ulimit nofile=4096:4096 --ulimit nproc=4096:4096)

work="$(mktemp -d /tmp/hotfire-compose-check.XXXXXX)"
hotfired_pid=""
prom_container="hotfire-compose-check-prometheus-$$"
project="hotfirecheck$$"
compose_started=0
cleanup() {
  set +e
  if [[ -n $hotfired_pid ]] && kill -0 "$hotfired_pid" 2>/dev/null; then
    kill -TERM "$hotfired_pid"; wait "$hotfired_pid"
  fi
  podman "${podman_global[@]}" rm -f "$prom_container" >/dev/null 2>&1
  podman "${podman_global[@]}" volume rm "$prom_container" >/dev/null 2>&1
  if ((compose_started)); then
    (cd "$repo/deploy" && podman-compose --podman-path "$work/podman" -p "$project" down -t 40 >/dev/null 2>&1)
    podman "${podman_global[@]}" volume rm "${project}_prometheus-data" "${project}_grafana-data" >/dev/null 2>&1
    podman network rm "${project}_hotfire" >/dev/null 2>&1
  fi
  rm -rf "$work"
}
trap cleanup EXIT

step() { printf '\n== %s\n' "$*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }
elapsed() { echo "$((SECONDS - $1)) s"; }

# Values read from compose.yaml itself, so the check follows the file.
compose_value() {
  "$py" - "$repo/deploy/compose.yaml" "$1" <<'EOF'
import re, sys, yaml
# ${NAME:-default} as compose resolves it with NAME unset.
doc = yaml.safe_load(re.sub(r"\$\{[A-Za-z_][A-Za-z0-9_]*:-([^}]*)\}", r"\1", open(sys.argv[1]).read()))
what = sys.argv[2]
if what == "prometheus-image":
    print(doc["services"]["prometheus"]["image"])
elif what == "prometheus-version":
    print(doc["services"]["prometheus"]["build"]["args"]["PROMETHEUS_VERSION"])
elif what == "hotfire-image":
    print(doc["services"]["hotfired"]["image"])
elif what == "hotfired-flags":
    print("\n".join(doc["services"]["hotfired"]["command"]))
EOF
}

# A free TCP port on 127.0.0.1 (for Prometheus' own listen address on the host network).
free_port() {
  "$py" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# JSON from Prometheus' API, checked by a Python expression over `d` (the parsed answer).
prom_check() {  # url expression [curl arguments: a query]
  local url=$1 expression=$2; shift 2
  curl -fsS --max-time 5 "$@" "$url" 2>/dev/null | "$py" -c "import json, sys; d = json.load(sys.stdin); sys.exit(0 if ($expression) else 1)"
}
wait_for() {  # seconds description command...
  local limit=$1 what=$2; shift 2
  local start=$SECONDS
  until "$@"; do
    ((SECONDS - start < limit)) || fail "$what: not within ${limit} s"
    sleep 1
  done
  echo "ok: $what ($(elapsed "$start"))"
}

prom_image="$(compose_value prometheus-image)"
hotfire_image="${HOTFIRE_IMAGE:-$(compose_value hotfire-image)}"

step "1. the Prometheus image $prom_image (deploy/prometheus/Containerfile)"
if ((rebuild)) || ! podman --storage-driver vfs image exists "$prom_image"; then
  start=$SECONDS
  buildah --storage-driver vfs bud --isolation chroot --format docker \
    --build-arg "PROMETHEUS_VERSION=$(compose_value prometheus-version)" \
    -f "$repo/deploy/prometheus/Containerfile" -t "$prom_image" "$repo/deploy/prometheus" >"$work/build.log" 2>&1 \
    || { tail -20 "$work/build.log"; fail "buildah bud of $prom_image"; }
  echo "ok: built $prom_image ($(elapsed "$start"))"
else
  echo "ok: $prom_image exists (--rebuild to build it again)"
fi
podman "${podman_global[@]}" run --rm "${run_limits[@]}" --entrypoint /usr/bin/prometheus \
  "$prom_image" --version 2>&1 | head -1

step "2. Prometheus (container, host network) scraping a host hotfired started with compose.yaml's flags"
[[ -x $build/server/hotfired ]] || fail "no $build/server/hotfired: build it (cmake --build build --target hotfired)"
mapfile -t flags < <(compose_value hotfired-flags)
args=()
for flag in "${flags[@]}"; do
  case "$flag" in
    --listen=*|--metrics_listen=*|--tenants=*) ;;  # rewritten below: loopback, free ports, the repo's file
    *) args+=("$flag") ;;
  esac
done
"$build/server/hotfired" "${args[@]}" --listen=127.0.0.1:0 --metrics_listen=127.0.0.1:0 \
  --port_file="$work/grpc.port" --metrics_port_file="$work/metrics.port" \
  --tenants="$repo/deploy/tenants.example.json" 2>"$work/hotfired.log" &
hotfired_pid=$!
wait_for 30 "hotfired listening with compose.yaml's flags" test -s "$work/metrics.port"
metrics_port="$(cat "$work/metrics.port")"
grpc_port="$(cat "$work/grpc.port")"

# The compose scrape file with its one target, hotfired:9464, pointed at the host's hotfired.
mkdir -p "$work/prometheus"
grep -q "'hotfired:9464'" "$repo/deploy/prometheus/prometheus.compose.yml" \
  || fail "prometheus.compose.yml does not target 'hotfired:9464'"
sed "s/'hotfired:9464'/'127.0.0.1:$metrics_port'/" "$repo/deploy/prometheus/prometheus.compose.yml" \
  >"$work/prometheus/prometheus.yml"
cp "$repo/deploy/prometheus/hotfire_rules.yml" "$work/prometheus/"
chmod -R a+rX "$work"
prom_port="$(free_port)"
start=$SECONDS
podman "${podman_global[@]}" run -d --name "$prom_container" "${run_limits[@]}" --network host --read-only \
  -v "$work/prometheus:/etc/prometheus:ro" -v "$prom_container:/var/lib/prometheus/metrics2" \
  "$prom_image" --config.file=/etc/prometheus/prometheus.yml --storage.tsdb.path=/var/lib/prometheus/metrics2 \
  --web.listen-address="127.0.0.1:$prom_port" >/dev/null
api="http://127.0.0.1:$prom_port/api/v1"
wait_for 90 "Prometheus ready on 127.0.0.1:$prom_port" curl -fs --max-time 2 -o /dev/null "http://127.0.0.1:$prom_port/-/ready"
wait_for 60 "target 127.0.0.1:$metrics_port (job hotfired) is up" prom_check "$api/targets" \
  "any(t['labels']['job'] == 'hotfired' and t['health'] == 'up' and t['scrapeUrl'] == 'http://127.0.0.1:$metrics_port/metrics' for t in d['data']['activeTargets'])"
expected_rules="$("$py" -c 'import sys, yaml; print(sum(len(g["rules"]) for g in yaml.safe_load(open(sys.argv[1]))["groups"]))' \
  "$repo/deploy/prometheus/hotfire_rules.yml")"
wait_for 30 "the $expected_rules rules of hotfire_rules.yml are loaded and evaluate" prom_check "$api/rules" \
  "sum(len(g['rules']) for g in d['data']['groups'] if g['name'] == 'hotfire') == $expected_rules and all(r['health'] == 'ok' for g in d['data']['groups'] for r in g['rules'])"
wait_for 30 "hotfired's own series (hotfire_*) are stored" prom_check "$api/query" \
  "d['data']['result'] and int(d['data']['result'][0]['value'][1]) > 0" \
  -G --data-urlencode 'query=count({__name__=~"hotfire_.+",job="hotfired"})'
curl -fsS "$api/targets" | "$py" -c '
import json, sys
for t in json.load(sys.stdin)["data"]["activeTargets"]:
    print("   target %s health=%s lastScrape=%s" % (t["scrapeUrl"], t["health"], t["lastScrape"]))'
curl -fsS "$api/rules" | "$py" -c '
import json, sys
for g in json.load(sys.stdin)["data"]["groups"]:
    print("   group %s: %s" % (g["name"], ", ".join("%s(%s)" % (r["name"], r["health"]) for r in g["rules"])))'
echo "ok: step 2 ($(elapsed "$start") from the container's start)"
podman "${podman_global[@]}" rm -f "$prom_container" >/dev/null
podman "${podman_global[@]}" volume rm "$prom_container" >/dev/null
kill -TERM "$hotfired_pid"; wait "$hotfired_pid" || fail "hotfired did not drain and exit 0 on SIGTERM"
hotfired_pid=""

step "3. podman-compose up of hotfired, dashboard and prometheus on a compose network"
if ((skip_compose)); then
  echo "skipped: --skip-compose"; exit 0
fi
if ! command -v podman-compose >/dev/null; then
  echo "skipped: podman-compose is not installed (apt-get install podman-compose)"; exit 0
fi
if ! podman --storage-driver vfs image exists "$hotfire_image"; then
  echo "skipped: no image $hotfire_image in podman's vfs storage (deploy/Dockerfile builds it)"; exit 0
fi
for port in 50051 8080 9090; do
  if curl -s --max-time 1 -o /dev/null "http://127.0.0.1:$port/"; then
    echo "skipped: 127.0.0.1:$port (published by compose.yaml) is in use on this host"; exit 0
  fi
done
# podman-compose puts --podman-args after the subcommand; the global options need a wrapper.
printf '#!/bin/sh\nexec podman %s "$@"\n' "${podman_global[*]}" >"$work/podman"
chmod +x "$work/podman"
start=$SECONDS
compose_started=1
(cd "$repo/deploy" && podman-compose --podman-path "$work/podman" -p "$project" \
   --podman-run-args "${run_limits[*]}" up -d hotfired dashboard prometheus) >"$work/compose-up.log" 2>&1 \
  || { tail -30 "$work/compose-up.log"; fail "podman-compose up"; }
echo "ok: podman-compose up ($(elapsed "$start"))"
wait_for 60 "hotfired's health check (hotfire-health-probe, liveness) passes" \
  "$work/podman" healthcheck run "${project}_hotfired_1"
# A bench on the host, through the published port: hotfired sees the engine's forwarding, not
# loopback, and takes the token only because of --allow_plaintext_tokens_from_any_peer.
awk '$1 == "mascotte" && $2 == "writer" {print $3}' "$repo/deploy/tenants.example.tokens.txt" >"$work/token"
start=$SECONDS
"$build/clients/cli/hotfire" replay --server 127.0.0.1:50051 --token_file "$work/token" --quiet --speed 0 \
  --recording "$repo/tests/data/reference_run/recording.csv" --config "$repo/configs/reference_run.json" \
  --out_dir "$work/replay" >"$work/replay.log" 2>&1 || { cat "$work/replay.log"; fail "hotfire replay through 127.0.0.1:50051"; }
peer="$("$work/podman" logs "${project}_hotfired_1" 2>&1 | grep -o '"event":"stream_attached".*' | grep -o '"peer":"[^"]*"' | head -1)"
echo "ok: the reference run replayed through the published port ($(elapsed "$start")); hotfired saw $peer"
[[ $peer != *127.0.0.1* ]] || echo "   (a loopback peer: this engine forwards from 127.0.0.1)"
wait_for 60 "the dashboard's page on 127.0.0.1:8080" curl -fs --max-time 2 -o /dev/null http://127.0.0.1:8080/
wait_for 60 "Prometheus (127.0.0.1:9090) scrapes hotfired:9464 by its service name" prom_check \
  "http://127.0.0.1:9090/api/v1/targets" \
  "any(t['scrapeUrl'] == 'http://hotfired:9464/metrics' and t['health'] == 'up' for t in d['data']['activeTargets'])"
start=$SECONDS
(cd "$repo/deploy" && podman-compose --podman-path "$work/podman" -p "$project" down -t 40) >"$work/compose-down.log" 2>&1
compose_started=0
podman "${podman_global[@]}" volume rm "${project}_prometheus-data" >/dev/null 2>&1 || true
podman network rm "${project}_hotfire" >/dev/null 2>&1 || true
echo "ok: podman-compose down ($(elapsed "$start"))"
echo
echo "check.sh: all steps passed"

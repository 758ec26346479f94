#!/bin/bash
# Runs Hotfire's container image for real and checks what an operator relies on:
#   deploy/container/test-image.sh [--image localhost/hotfire:0.1.0] [--cli build/clients/cli/hotfire]
# Needs the image (deploy/container/build-image.sh) and the host's `hotfire` CLI (a normal build).
# podman with the vfs storage driver, runc, cgroupfs and the host network (the setup that works
# on this project's machines, as root); every port is a free one on 127.0.0.1.
#
# Checks, each timed:
#   1. hotfired starts in a container with a read-only root filesystem, configured by an
#      environment variable (HOTFIRE_LISTEN) and an argument (--metrics_listen), the example
#      tenants mounted at /etc/hotfire/tenants/tenants.json; it runs as uid 10001 (seen from the
#      host's /proc) and cannot write to /.
#   2. hotfire-health-probe inside the container: liveness and readiness SERVING; the image's
#      recorded HEALTHCHECK (podman inspect) is the liveness check and `podman healthcheck run`
#      says healthy.
#   3. The host's `hotfire replay` of the reference run against it gives outputs.csv and
#      episodes.csv byte for byte equal to the offline `hotfire detect` of the same recording.
#      The image's own `hotfire detect` (a Release build) writes the same files as the host's.
#   4. /metrics answers from the container and counts the replay's 60 000 samples.
#   5. hotfire-dashboard from the image (--entrypoint) serves its page and uPlot, logs a token in
#      against the containerised hotfired and lists the replayed run; --tls_cert is refused with
#      exit 2 naming nginx (the dashboard's HTTPS is nginx's); hotfired over TLS from an
#      openssl-made certificate mounted at /etc/hotfire/tls,
#      its HEALTHCHECK through HOTFIRE_HEALTHCHECK_TLS_CA, the host CLI connecting with --tls_ca.
#   6. SIGTERM (podman's stop signal) with a run streaming: readiness NOT_SERVING, liveness and the
#      HEALTHCHECK still good, the run goes on to its end with results equal to `hotfire detect`'s,
#      then hotfired exits 0 with no session lost; podman stop ends the dashboard with exit 0.
# Every container it starts is removed on exit (trap), whatever happened.
set -euo pipefail

here="$(cd "$(dirname "$0")/../.." && pwd)"
image=localhost/hotfire:0.1.0
cli="$here/build/clients/cli/hotfire"
while (($#)); do
  case "$1" in
    --image) image="$2"; shift 2 ;;
    --cli) cli="$2"; shift 2 ;;
    *) echo "test-image: unknown argument '$1' (known: --image NAME, --cli PATH)" >&2; exit 2 ;;
  esac
done

podman=(podman --storage-driver vfs)
run=("${podman[@]}" run --runtime /usr/sbin/runc --cgroup-manager cgroupfs
     --ulimit nofile=4096:4096 --ulimit nproc=4096:4096 --network host)
recording="$here/tests/data/reference_run/recording.csv"
config="$here/configs/reference_run.json"
token="$(awk '$1 == "demo" && $2 == "writer" {print $3}' "$here/deploy/tenants.example.tokens.txt")"

fail() { echo "test-image: FAILED: $*" >&2; exit 1; }
# podman's own complaints (no systemd here for health-check timers) go to $tmp/podman.err, shown
# when the test fails.
[[ -x $cli ]] || fail "no hotfire CLI at $cli (build it: cmake --build build --target hotfire, or pass --cli)"
"${podman[@]}" image exists "$image" || fail "no image $image (deploy/container/build-image.sh builds it)"
for tool in curl openssl /usr/bin/python3; do
  command -v "$tool" >/dev/null || fail "$tool is missing (apt-get install curl openssl python3)"
done

tmp="$(mktemp -d /tmp/hotfire-test-image.XXXXXX)"
containers=()
cleanup() {
  local status=$?
  for c in "${containers[@]}"; do "${podman[@]}" rm -f -v -t 0 "$c" >/dev/null 2>&1 || true; done
  ((status == 0)) || [[ ! -s $tmp/podman.err ]] || { echo "test-image: podman said:" >&2; cat "$tmp/podman.err" >&2; }
  rm -rf "$tmp"
  exit "$status"
}
trap cleanup EXIT

passed=0
step_start=$SECONDS
step() { step_start=$SECONDS; echo "test-image: $*" >&2; }
ok() { passed=$((passed + 1)); echo "test-image:   ok ($((SECONDS - step_start)) s): $*" >&2; }

# Free loopback ports (bound to port 0 and released; nothing else here races for them).
free_port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
grpc_port="$(free_port)"; metrics_port="$(free_port)"; http_port="$(free_port)"; https_port="$(free_port)"
tls_grpc_port="$(free_port)"

# Polls `command...` once a second until it succeeds, at most $1 seconds.
wait_for() {
  local limit="$1"; shift
  for ((i = 0; i < limit; i++)); do
    "$@" >/dev/null 2>&1 && return 0
    sleep 1
  done
  return 1
}

# 1. hotfired, read-only, non-root.
step "starting hotfired from $image on 127.0.0.1:$grpc_port (metrics $metrics_port), read-only root"
name="hotfire-test-$$"
containers+=("$name")
"${run[@]}" -d --name "$name" --read-only \
  -v "$here/deploy/tenants.example.json:/etc/hotfire/tenants/tenants.json:ro" \
  -e HOTFIRE_LISTEN="127.0.0.1:$grpc_port" -e HOTFIRE_DRAIN_TIMEOUT=60s \
  "$image" --metrics_listen="127.0.0.1:$metrics_port" >/dev/null 2>>"$tmp/podman.err"
probe() { "${podman[@]}" exec "$name" hotfire-health-probe --addr "127.0.0.1:$grpc_port" --service "$1"; }
wait_for 60 probe hotfire.liveness || { "${podman[@]}" logs "$name" >&2; fail "hotfired did not answer health checks within 60 s"; }
ok "hotfired answers on 127.0.0.1:$grpc_port"

step "the process runs as uid 10001 and / is read-only"
pid="$("${podman[@]}" inspect --format '{{.State.Pid}}' "$name")"
uids="$(awk '/^Uid:/ {print $2, $3, $4, $5}' "/proc/$pid/status")"
gids="$(awk '/^Gid:/ {print $2, $3, $4, $5}' "/proc/$pid/status")"
[[ $uids == "10001 10001 10001 10001" ]] || fail "hotfired (host pid $pid) runs with uids '$uids', not 10001"
[[ $gids == "10001 10001 10001 10001" ]] || fail "hotfired (host pid $pid) runs with gids '$gids', not 10001"
[[ "$(cat "/proc/$pid/comm")" == hotfired ]] || fail "the container's process is $(cat "/proc/$pid/comm"), not hotfired"
if "${podman[@]}" exec "$name" bash -c 'echo x > /usr/local/written-by-test' 2>/dev/null; then
  fail "the root filesystem is writable despite --read-only"
fi
ok "uid/gid 10001 (host /proc/$pid/status), writing under / refused"

# 2. Health: the probe inside, the recorded HEALTHCHECK, podman's own run of it.
step "health checks"
[[ "$(probe hotfire.liveness)" == "SERVING: 127.0.0.1:$grpc_port service \"hotfire.liveness\"" ]] ||
  fail "liveness: $(probe hotfire.liveness || true)"
probe hotfire.v1.SessionService | grep -q '^SERVING' || fail "readiness: $(probe hotfire.v1.SessionService || true)"
healthcheck="$("${podman[@]}" image inspect --format '{{json .Config.Healthcheck}}' "$image")"
grep -q 'hotfire-healthcheck' <<<"$healthcheck" || fail "the image records no HEALTHCHECK (built without --format docker?): $healthcheck"
"${podman[@]}" exec "$name" hotfire-healthcheck >/dev/null || fail "the image's health command fails inside the container"
# podman schedules health checks through systemd timers, which this machine has not (it says so
# on stderr); `podman healthcheck run` runs the image's check once and records its result.
"${podman[@]}" healthcheck run "$name" 2>>"$tmp/podman.err" || fail "podman healthcheck run: unhealthy"
health="$("${podman[@]}" inspect --format '{{.State.Health.Status}} {{range .State.Health.Log}}{{.Output}}{{end}}' "$name")"
[[ $health == "healthy SERVING: 127.0.0.1:$grpc_port service \"hotfire.liveness\"" ]] ||
  fail "podman's recorded health: '$health'"
ok "liveness and readiness SERVING inside; HEALTHCHECK $healthcheck; podman healthcheck run: $health"

# 3. The reference run replayed against the container equals the offline detector.
step "replaying the reference run against the container (host CLI) and detecting it offline"
"$cli" detect --quiet --recording "$recording" --config "$config" --out_dir "$tmp/detect" >/dev/null
HOTFIRE_TOKEN="$token" "$cli" replay --speed 0 --progress never --recording "$recording" --config "$config" \
  --run_id "container-test-$$" --batch_samples 500 --out_dir "$tmp/replay" \
  --server "127.0.0.1:$grpc_port" >"$tmp/replay.out" 2>"$tmp/replay.err" ||
  { cat "$tmp/replay.err" >&2; fail "hotfire replay against the container failed"; }
cmp -s "$tmp/detect/outputs.csv" "$tmp/replay/outputs.csv" || fail "outputs.csv differs from hotfire detect's"
cmp -s "$tmp/detect/episodes.csv" "$tmp/replay/episodes.csv" || fail "episodes.csv differs from hotfire detect's"
outputs=$(($(wc -l <"$tmp/replay/outputs.csv") - 1)); episodes=$(($(wc -l <"$tmp/replay/episodes.csv") - 1))
((outputs > 0 && episodes > 0)) || fail "the replay produced $outputs outputs and $episodes episodes"
ok "outputs.csv ($outputs rows) and episodes.csv ($episodes episodes) equal hotfire detect's byte for byte"

step "the image's own hotfire CLI: detect of the same recording, inside a container"
mkdir -p "$tmp/inside" && chmod 0777 "$tmp/inside"  # written by uid 10001
"${run[@]}" --rm --read-only --no-healthcheck --entrypoint hotfire \
  -v "$recording:/data/recording.csv:ro" -v "$config:/data/config.json:ro" -v "$tmp/inside:/out" "$image" \
  detect --quiet --recording /data/recording.csv --config /data/config.json --out_dir /out/detect \
  >/dev/null 2>>"$tmp/podman.err" || fail "hotfire detect inside the container failed"
cmp -s "$tmp/detect/outputs.csv" "$tmp/inside/detect/outputs.csv" || fail "the image's hotfire detect differs from the host's"
cmp -s "$tmp/detect/episodes.csv" "$tmp/inside/detect/episodes.csv" || fail "the image's episodes.csv differs from the host's"
ok "the image's Release build detects byte for byte what the host's build does"

# 4. Metrics.
step "/metrics from the container"
curl -fsS "http://127.0.0.1:$metrics_port/metrics" >"$tmp/metrics.txt" || fail "no /metrics on 127.0.0.1:$metrics_port"
samples="$(awk '$1 == "hotfire_samples_accepted_total{tenant=\"demo\"}" {print $2}' "$tmp/metrics.txt")"
expected=$(($(wc -l <"$recording") - 1))
if [[ -z $samples ]] || (($(printf '%.0f' "$samples") != expected)); then
  fail "hotfire_samples_accepted_total{tenant=\"demo\"} is '$samples', the recording has $expected samples"
fi
ok "hotfire_samples_accepted_total{tenant=\"demo\"} = $samples (the recording's $expected samples)"

# 5. The dashboard from the same image, over HTTP and then HTTPS.
step "hotfire-dashboard from the image on 127.0.0.1:$http_port"
dash="hotfire-dashboard-test-$$"
containers+=("$dash")
"${run[@]}" -d --name "$dash" --read-only --no-healthcheck --entrypoint hotfire-dashboard "$image" \
  --listen="127.0.0.1:$http_port" --hotfired="127.0.0.1:$grpc_port" >/dev/null
page() { curl -fsS "$@"; }
wait_for 30 page "http://127.0.0.1:$http_port/" || { "${podman[@]}" logs "$dash" >&2; fail "the dashboard did not serve its page"; }
page "http://127.0.0.1:$http_port/" | grep -q '/vendor/uPlot.iife.min.js' || fail "the dashboard's page is not index.html"
page "http://127.0.0.1:$http_port/vendor/uPlot.iife.min.js" >"$tmp/uplot.js"
(($(wc -c <"$tmp/uplot.js") > 10000)) || fail "uPlot served from the image is $(wc -c <"$tmp/uplot.js") bytes"
login() {
  curl -fsS "$@" -c "$tmp/cookies" -b "$tmp/cookies" -H 'Content-Type: application/json' -H 'X-Hotfire-Dashboard: 1' \
    -d "{\"token\":\"$token\"}"
}
login "http://127.0.0.1:$http_port/api/login" | grep -q '"tenant":"demo"' || fail "logging in to the dashboard failed"
curl -fsS -b "$tmp/cookies" "http://127.0.0.1:$http_port/api/sessions?closed=1" | grep -q "container-test-$$" ||
  fail "the dashboard does not list the replayed run container-test-$$"
ok "page, uPlot ($(wc -c <"$tmp/uplot.js") bytes), login as demo writer, the replayed run listed"

step "the certificate for TLS (mounted at /etc/hotfire/tls); hotfire-dashboard refuses --tls_cert, naming nginx"
mkdir -p "$tmp/tls"
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout "$tmp/tls/ca.key" \
  -out "$tmp/tls/ca.pem" -days 1 -subj "/CN=hotfire-test-ca" 2>/dev/null
printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth\n' >"$tmp/tls/server.ext"
openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout "$tmp/tls/server.key" \
  -out "$tmp/tls/server.csr" -subj "/CN=dashboard" 2>/dev/null
openssl x509 -req -in "$tmp/tls/server.csr" -CA "$tmp/tls/ca.pem" -CAkey "$tmp/tls/ca.key" -set_serial 1 -days 1 \
  -extfile "$tmp/tls/server.ext" -out "$tmp/tls/server.pem" 2>/dev/null
chmod 0755 "$tmp/tls"; chmod 0644 "$tmp/tls/server.key" "$tmp/tls/server.pem"  # readable by uid 10001
# The dashboard serves no TLS itself (nginx in front: deploy/nginx/dashboard.conf); an old flag
# file with --tls_cert must stop it with exit 2 and the replacement named, not crash-loop.
set +e
refusal="$("${run[@]}" --rm --read-only --no-healthcheck -v "$tmp/tls:/etc/hotfire/tls:ro" --entrypoint hotfire-dashboard \
  "$image" --listen="127.0.0.1:$https_port" --hotfired="127.0.0.1:$grpc_port" \
  --tls_cert=/etc/hotfire/tls/server.pem --tls_key=/etc/hotfire/tls/server.key 2>&1)"
status=$?
set -e
((status == 2)) || fail "hotfire-dashboard --tls_cert exited $status (expected 2): $refusal"
grep -q 'deploy/nginx/dashboard.conf' <<<"$refusal" || fail "the --tls_cert refusal does not name nginx's configuration: $refusal"
ok "--tls_cert refused with exit 2 naming deploy/nginx/dashboard.conf"

step "hotfired over TLS from /etc/hotfire/tls on 127.0.0.1:$tls_grpc_port, the HEALTHCHECK with HOTFIRE_HEALTHCHECK_TLS_CA"
chmod 0644 "$tmp/tls/ca.pem"
tls_hotfired="hotfire-tls-test-$$"
containers+=("$tls_hotfired")
"${run[@]}" -d --name "$tls_hotfired" --read-only -v "$tmp/tls:/etc/hotfire/tls:ro" \
  -v "$here/deploy/tenants.example.json:/etc/hotfire/tenants/tenants.json:ro" \
  -e HOTFIRE_LISTEN="127.0.0.1:$tls_grpc_port" -e HOTFIRE_METRICS_LISTEN= \
  -e HOTFIRE_TLS_CERT=/etc/hotfire/tls/server.pem -e HOTFIRE_TLS_KEY=/etc/hotfire/tls/server.key \
  -e HOTFIRE_HEALTHCHECK_TLS_CA=/etc/hotfire/tls/ca.pem "$image" >/dev/null 2>>"$tmp/podman.err"
tls_probe() { "${podman[@]}" exec "$tls_hotfired" hotfire-health-probe --addr "127.0.0.1:$tls_grpc_port" \
  --service hotfire.liveness --tls_ca /etc/hotfire/tls/ca.pem; }
wait_for 60 tls_probe || { "${podman[@]}" logs "$tls_hotfired" >&2; fail "hotfired with TLS did not answer"; }
"${podman[@]}" healthcheck run "$tls_hotfired" 2>>"$tmp/podman.err" || fail "the HEALTHCHECK fails against the TLS hotfired"
plain="$("${podman[@]}" exec "$tls_hotfired" hotfire-health-probe --addr "127.0.0.1:$tls_grpc_port" \
  --service hotfire.liveness --timeout_s 2 2>&1 || true)"
[[ $plain == UNREACHABLE* ]] || fail "a plaintext probe of the TLS hotfired said '$plain'"
HOTFIRE_TOKEN="$token" "$cli" sessions list --server "127.0.0.1:$tls_grpc_port" --tls_ca "$tmp/tls/ca.pem" \
  >"$tmp/tls-sessions.txt" 2>&1 || { cat "$tmp/tls-sessions.txt" >&2; fail "hotfire sessions list over TLS failed"; }
ok "TLS only (a plaintext probe is UNREACHABLE), podman healthcheck run healthy, the host CLI lists sessions over TLS"

# 6. SIGTERM drains: with a run streaming (the reference run at 6x, ~10 s), `podman stop` makes
#    hotfired not ready but still alive (so the HEALTHCHECK keeps it), the run goes on to its end
#    with the same results, and hotfired then exits 0 with no session lost.
step "SIGTERM while a run streams: drain, the run finishes, exit 0"
HOTFIRE_TOKEN="$token" "$cli" replay --speed 6 --progress never --recording "$recording" --config "$config" \
  --run_id "container-drain-$$" --batch_samples 100 --out_dir "$tmp/drained" \
  --server "127.0.0.1:$grpc_port" >"$tmp/drained.out" 2>"$tmp/drained.err" &
replay_pid=$!
wait_for 30 grep -q "session " "$tmp/drained.err" || fail "the drained replay did not create its session"
# podman stop sends the image's STOPSIGNAL (SIGTERM), then SIGKILL after -t; but podman refuses
# `exec` into a container it is stopping, so the signal is sent with podman kill to probe inside
# during the drain, and podman wait collects the exit code.
"${podman[@]}" kill --signal TERM "$name" >/dev/null 2>>"$tmp/podman.err"
not_ready() { [[ "$(probe hotfire.v1.SessionService || true)" == NOT_SERVING* ]]; }  # the probe exits 1 then
wait_for 30 not_ready || fail "readiness did not turn NOT_SERVING after SIGTERM"
probe hotfire.liveness | grep -q '^SERVING' || fail "liveness is not SERVING while draining"
"${podman[@]}" healthcheck run "$name" 2>>"$tmp/podman.err" || fail "the image's HEALTHCHECK fails while draining"
kill -0 "$replay_pid" 2>/dev/null || fail "the run ended before the drain was seen (too fast to test the drain)"
wait "$replay_pid" || { cat "$tmp/drained.err" >&2; fail "the replay streaming during the drain failed"; }
cmp -s "$tmp/detect/outputs.csv" "$tmp/drained/outputs.csv" || fail "the drained run's outputs.csv differs from hotfire detect's"
cmp -s "$tmp/detect/episodes.csv" "$tmp/drained/episodes.csv" || fail "the drained run's episodes.csv differs"
code="$(timeout 90 "${podman[@]}" wait "$name" 2>>"$tmp/podman.err")" || fail "hotfired did not exit within 90 s of SIGTERM"
"${podman[@]}" logs "$name" >"$tmp/hotfired.log" 2>&1
[[ $code == 0 ]] || { tail -5 "$tmp/hotfired.log" >&2; fail "hotfired exited $code after SIGTERM"; }
grep '"event":"draining"' "$tmp/hotfired.log" | grep -q '"open_sessions":1' ||
  fail "no draining line with the open session in hotfired's log"
grep -q '"event":"stopped","sessions_lost":0' "$tmp/hotfired.log" || fail "no 'stopped' (sessions_lost 0) line in hotfired's log"
ok "not ready but alive and healthy while draining; the open run finished equal to hotfire detect; exit 0, no session lost"

step "podman stop of the dashboard"
"${podman[@]}" stop -t 30 "$dash" >/dev/null 2>>"$tmp/podman.err"
code="$("${podman[@]}" inspect --format '{{.State.ExitCode}}' "$dash")"
[[ $code == 0 ]] || fail "hotfire-dashboard exited $code after podman stop"
ok "hotfire-dashboard exited 0"

echo "test-image: $passed passed, 0 failed (total $SECONDS s)"

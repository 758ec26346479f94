#!/usr/bin/env bash
# The main job, live: build Hotfire, simulate the reference run, start hotfired on loopback with
# the example demo tenant, replay the run through it (real time by default) printing the alarms
# as they arrive, then score the live episodes against the run's labels; then run the paper's
# detector configurations on the same run offline, print their detection table and write the
# figures. The web dashboard (hotfire-dashboard) follows the run live: open the address it prints
# and log in with the demo token it prints.
# Usage: scripts/demo.sh [--speed N] [--out DIR] [--dashboard_port P]
#   --speed N            replay at N x real time (default 1: the 60 s run takes a minute; 0: flat out)
#   --out DIR            where everything goes (default out/demo)
#   --dashboard_port P   the dashboard's loopback port (default 8080; 0: any free port)
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/demo
speed=1
dashboard_port=8080
while (($#)); do
  case $1 in
    --speed) speed=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --dashboard_port) dashboard_port=$2; shift 2 ;;
    *) echo "usage: scripts/demo.sh [--speed N] [--out DIR] [--dashboard_port P]" >&2; exit 2 ;;
  esac
done

scripts/install-deps.sh
echo "== building the three programs the demo runs" >&2
scripts/build.sh --target hotfire --target hotfired --target hotfire-dashboard
hotfire=build/clients/cli/hotfire
hotfired=build/server/hotfired
dashboard=build/clients/dashboard/hotfire-dashboard

echo "== simulating the reference run (60 s at 1 kHz, a 0.5 % leak from 37 s to 48.5 s)" >&2
"$hotfire" simulate --quiet --out_dir "$out/run"

# hotfired on a free loopback port, with the example tenants (their tokens are for loopback
# demos only: deploy/tenants.example.tokens.txt). Stopped (SIGTERM: a graceful drain) on exit.
# Its replay buffer holds the whole 60 s run, so a dashboard opened late still draws it all.
mkdir -p "$out/live"
rm -f "$out/hotfired.port" "$out/dashboard.port" "$out/metrics.port"
"$hotfired" --listen 127.0.0.1:0 --port_file "$out/hotfired.port" --tenants deploy/tenants.example.json \
  --replay_buffer_samples 100000 --drain_timeout_s 5 \
  --metrics_listen 127.0.0.1:0 --metrics_port_file "$out/metrics.port" 2>"$out/hotfired.log" &
hotfired_pid=$!
dashboard_pid=
trap 'kill -TERM $dashboard_pid $hotfired_pid 2>/dev/null || true; wait $dashboard_pid $hotfired_pid 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do
  [[ -s $out/hotfired.port ]] && break
  kill -0 $hotfired_pid 2>/dev/null || { cat "$out/hotfired.log" >&2; exit 1; }
  sleep 0.1
done
port=$(cat "$out/hotfired.port")
echo "== hotfired listening on 127.0.0.1:$port (log: $out/hotfired.log)" >&2
[[ -s $out/metrics.port ]] && echo "   Prometheus metrics: http://127.0.0.1:$(cat "$out/metrics.port")/metrics" >&2

"$dashboard" --listen "127.0.0.1:$dashboard_port" --port_file "$out/dashboard.port" --hotfired "127.0.0.1:$port" \
  2>"$out/dashboard.log" &
dashboard_pid=$!
for _ in $(seq 1 100); do
  [[ -s $out/dashboard.port ]] && break
  kill -0 $dashboard_pid 2>/dev/null || { cat "$out/dashboard.log" >&2; exit 1; }
  sleep 0.1
done
demo_token=$(awk '$1 == "demo" && $2 == "writer" {print $3}' deploy/tenants.example.tokens.txt)
echo "== dashboard: open http://127.0.0.1:$(cat "$out/dashboard.port")/ and log in with the demo token" >&2
echo "   $demo_token   (log: $out/dashboard.log)" >&2
if [[ -t 0 && $speed != 0 ]]; then
  read -r -t 30 -p "   press Enter when the page is open (the replay starts in 30 s anyway) " || true
  echo >&2
fi

export HOTFIRE_TOKEN=$(awk '$1 == "demo" && $2 == "writer" {print $3}' deploy/tenants.example.tokens.txt)
run_id="demo-$(date -u +%Y%m%dT%H%M%SZ)"
echo "== replaying the run through hotfired at ${speed}x (alarms print as they arrive)" >&2
"$hotfire" replay --server "127.0.0.1:$port" --recording "$out/run/recording.csv" \
  --config configs/reference_run.json --run_id "$run_id" --speed "$speed" --out_dir "$out/live"

echo
echo "== the live run's alarm episodes scored against its labels"
"$hotfire" evaluate --quiet --config configs/reference_run.json --recording "$out/run/recording.csv" \
  --labels "$out/run/labels.csv" --episodes "$out/live/episodes.csv"

echo
echo "== the paper's configurations on the same run (offline), and the figures" >&2
/usr/bin/python3 scripts/reproduce_paper.py --hotfire "$hotfire" --recording_dir "$out/run" --out "$out" \
  --reference_only

echo
echo "Live outputs and episodes (the same files 'hotfire detect' writes): $out/live/"
echo "Figures: $out/reference/figures/   Per-sample outputs and episodes of the paper's configurations: $out/reference/"
echo "The whole reproduction (grid over leak size x operating point x seeds) is"
echo "  /usr/bin/python3 scripts/reproduce_paper.py   (docs/paper-reproduction.md)"
echo "Hotfire is advisory: its flags inform people and bench logic; it is never the interlock."
if [[ -t 0 ]]; then
  echo
  read -r -p "The dashboard still shows the run at http://127.0.0.1:$(cat "$out/dashboard.port")/; press Enter to stop it and hotfired. " || true
fi

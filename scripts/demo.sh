#!/usr/bin/env bash
# The main job, live: build Hotfire, simulate the reference run, start hotfired on loopback with
# the example demo tenant, replay the run through it (real time by default) printing the alarms
# as they arrive, then score the live episodes against the run's labels; then run the paper's
# detector configurations on the same run offline, print their detection table and write the
# figures.
# Usage: scripts/demo.sh [--speed N] [--out DIR]
#   --speed N   replay at N x real time (default 1: the 60 s run takes a minute; 0: flat out)
#   --out DIR   where everything goes (default out/demo)
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/demo
speed=1
while (($#)); do
  case $1 in
    --speed) speed=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "usage: scripts/demo.sh [--speed N] [--out DIR]" >&2; exit 2 ;;
  esac
done

scripts/install-deps.sh
echo "== building" >&2
scripts/build.sh
hotfire=build/clients/cli/hotfire
hotfired=build/server/hotfired

echo "== simulating the reference run (60 s at 1 kHz, a 0.5 % leak from 37 s to 48.5 s)" >&2
"$hotfire" simulate --quiet --out_dir "$out/run"

# hotfired on a free loopback port, with the example tenants (their tokens are for loopback
# demos only: deploy/tenants.example.tokens.txt). Stopped (SIGTERM: a graceful drain) on exit.
mkdir -p "$out/live"
rm -f "$out/hotfired.port"
"$hotfired" --listen 127.0.0.1:0 --port_file "$out/hotfired.port" --tenants deploy/tenants.example.json \
  --drain_timeout 5s 2>"$out/hotfired.log" &
hotfired_pid=$!
trap 'kill -TERM $hotfired_pid 2>/dev/null || true; wait $hotfired_pid 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do
  [[ -s $out/hotfired.port ]] && break
  kill -0 $hotfired_pid 2>/dev/null || { cat "$out/hotfired.log" >&2; exit 1; }
  sleep 0.1
done
port=$(cat "$out/hotfired.port")
echo "== hotfired listening on 127.0.0.1:$port (log: $out/hotfired.log)" >&2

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

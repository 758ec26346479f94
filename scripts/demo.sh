#!/usr/bin/env bash
# The main job: build Hotfire, simulate the reference run, run the paper's detector
# configurations on it, print the detection table and write the figures.
# Usage: scripts/demo.sh [--out DIR]   (default out/demo)
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/demo
if [[ ${1:-} == --out ]]; then out=$2; fi

scripts/install-deps.sh
echo "== building" >&2
scripts/build.sh
hotfire=build/clients/cli/hotfire

echo "== simulating the reference run (60 s at 1 kHz, a 0.5 % leak from 37 s to 48.5 s)" >&2
"$hotfire" simulate --out_dir "$out/run"

echo "== detecting and scoring the paper's configurations" >&2
/usr/bin/python3 scripts/reproduce_paper.py --hotfire "$hotfire" --recording_dir "$out/run" --out "$out" \
  --reference_only

echo
echo "Figures: $out/reference/figures/   Per-sample outputs and episodes: $out/reference/"
echo "The whole reproduction (grid over leak size x operating point x seeds) is"
echo "  /usr/bin/python3 scripts/reproduce_paper.py   (docs/paper-reproduction.md)"
echo "Hotfire is advisory: its flags inform people and bench logic; it is never the interlock."

#!/usr/bin/env bash
# Configures and builds Hotfire into build/ (RelWithDebInfo, line tables: cmake/HotfireTarget.cmake).
# Usage: scripts/build.sh [--target T]... [cmake args...]
#   --target T   build T (and what it needs) instead of everything; repeatable. The demo builds
#                only its three programs this way, not the tests and benchmarks.
set -euo pipefail
cd "$(dirname "$0")/.."
targets=()
while (($#)) && [[ $1 == --target ]]; do
  (($# >= 2)) || { echo "build.sh: --target needs a target name" >&2; exit 2; }
  targets+=("$2"); shift 2
done
cmake -S . -B build -G Ninja "$@" >/dev/null
if ((${#targets[@]})); then
  cmake --build build -j"$(nproc)" --target "${targets[@]}"
else
  cmake --build build -j"$(nproc)"
fi

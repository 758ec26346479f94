#!/usr/bin/env bash
# Configures and builds Hotfire into build/ (RelWithDebInfo). Usage: scripts/build.sh [cmake args...]
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja "$@" >/dev/null
cmake --build build -j"$(nproc)"

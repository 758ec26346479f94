#!/usr/bin/env bash
# The test command: installs what is missing, then builds and runs every test in a normal build
# (build/), then the in-process tests (ctest label "unit") again under AddressSanitizer +
# UndefinedBehaviorSanitizer (build-asan/). The end-to-end tests (label "e2e": real hotfired,
# CLI, Prometheus, browser, nginx processes) run once, in the normal build: tiered so that the
# whole command stays well within CI's time.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
jobs=$(nproc)

echo "== build (RelWithDebInfo)"
cmake -S . -B build -G Ninja >/dev/null
cmake --build build -j"$jobs"
echo "== tests"
(cd build && ctest --output-on-failure -j"$jobs")

echo "== build (ASan + UBSan)"
cmake -S . -B build-asan -G Ninja -DHOTFIRE_SANITIZE=ON -DHOTFIRE_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-asan -j"$jobs"
echo "== in-process tests under sanitizers"
(cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --output-on-failure -j"$jobs" -L unit)

#!/usr/bin/env bash
# The test command: installs what is missing, then builds and runs every test in a normal build
# (build/), then the in-process tests (ctest label "unit") again under AddressSanitizer +
# UndefinedBehaviorSanitizer (build-asan/), then a short libFuzzer run of each fuzz target (build-fuzz/,
# clang). The end-to-end tests (label "e2e": real hotfired,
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
cmake --build build-asan -j"$jobs" --target hotfire_unit_tests  # only what the pass below runs
echo "== in-process tests under sanitizers"
(cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --output-on-failure -j"$jobs" -L unit)

echo "== fuzzing (libFuzzer, clang 14, ASan + UBSan): a short run of each target"
cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DHOTFIRE_FUZZ=ON -DHOTFIRE_BUILD_TESTS=OFF \
  -DHOTFIRE_BUILD_BENCHMARKS=OFF >/dev/null
# 15 s each (docs/fuzzing.md): seeds from fuzz/corpus/<name>/, what a run adds kept in build-fuzz/.
fuzz_targets="journal_decode recording_csv labels_csv run_config tenants batch_validation"
cmake --build build-fuzz -j"$jobs" --target $(for t in $fuzz_targets; do printf '%s_fuzzer ' "$t"; done)
for target in $fuzz_targets; do
  seeds=$target; [ "$target" = journal_decode ] && seeds=journal
  dict=(); [ -f "fuzz/$target.dict" ] && dict=(-dict="fuzz/$target.dict")
  mkdir -p "build-fuzz/corpus-$target"
  build-fuzz/fuzz/"$target"_fuzzer "${dict[@]}" "build-fuzz/corpus-$target" "fuzz/corpus/$seeds" -max_total_time=15 \
    -print_final_stats=1 2>"build-fuzz/${target}_fuzzer.log" || { tail -n 40 "build-fuzz/${target}_fuzzer.log"; exit 1; }
  printf '%s_fuzzer: ' "$target"; grep -E '^stat::number_of_executed_units' "build-fuzz/${target}_fuzzer.log" || true
done

#!/usr/bin/env bash
# The test command: installs what is missing, then
#   1. builds everything with GCC (build/, RelWithDebInfo) and runs every test once there;
#   2. builds the in-process tests (ctest label "unit") and the libFuzzer targets with clang 14 under
#      AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/), which also compiles every target
#      with clang's -Wthread-safety -Werror, runs the unit tests again there, then a short run of each
#      fuzz target.
# The end-to-end tests (label "e2e": real hotfired, CLI, Prometheus, browser, nginx processes) run
# once, in the GCC build: tiered so that the whole command stays well within CI's time.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
jobs=$(nproc)

echo "== build (GCC, RelWithDebInfo)"
# The clang tree below checks thread safety as it compiles: no second pass of that here.
cmake -S . -B build -G Ninja -DHOTFIRE_THREAD_SAFETY_TEST=OFF >/dev/null
cmake --build build -j"$jobs"
echo "== tests"
(cd build && ctest --output-on-failure -j"$jobs")

echo "== build (clang 14, ASan + UBSan, -Wthread-safety; unit tests and fuzz targets)"
# One sanitizer tree for both: the libraries the fuzzers exercise carry libFuzzer's coverage
# instrumentation (fuzz/CMakeLists.txt), which the unit tests linked against them run through too.
fuzz_targets="journal_decode recording_csv labels_csv run_config tenants batch_validation"
# (A build-asan/ of an earlier GCC sanitizer tree is configured afresh: CMake keeps a tree's compiler.)
grep -qs 'CMAKE_CXX_COMPILER:.*clang++-14' build-asan/CMakeCache.txt || rm -rf build-asan
cmake -S . -B build-asan -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DHOTFIRE_SANITIZE=ON -DHOTFIRE_FUZZ=ON \
  -DHOTFIRE_BUILD_BENCHMARKS=OFF >/dev/null
# Only what the passes below run, and hotfired (its main is server code the analysis must see).
cmake --build build-asan -j"$jobs" --target hotfire_unit_tests hotfired \
  $(for t in $fuzz_targets; do printf '%s_fuzzer ' "$t"; done)
echo "== in-process tests under sanitizers"
(cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --output-on-failure -j"$jobs" -L unit)

echo "== fuzzing (libFuzzer): a short run of each target"
# 15 s each (docs/fuzzing.md): seeds from fuzz/corpus/<name>/, what a run adds kept in build-asan/.
for target in $fuzz_targets; do
  seeds=$target; [ "$target" = journal_decode ] && seeds=journal
  dict=(); [ -f "fuzz/$target.dict" ] && dict=(-dict="fuzz/$target.dict")
  mkdir -p "build-asan/corpus-$target"
  build-asan/fuzz/"$target"_fuzzer "${dict[@]}" "build-asan/corpus-$target" "fuzz/corpus/$seeds" -max_total_time=15 \
    -print_final_stats=1 2>"build-asan/${target}_fuzzer.log" || { tail -n 40 "build-asan/${target}_fuzzer.log"; exit 1; }
  printf '%s_fuzzer: ' "$target"; grep -E '^stat::number_of_executed_units' "build-asan/${target}_fuzzer.log" || true
done

#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (ASan + UBSan + libFuzzer) and runs each for
# a fixed time (docs/robustness.md "Fuzzing and sanitizers").
#
#   scripts/run_fuzzers.sh [SECONDS_PER_TARGET] [TARGET ...]   # default 60 s, every target
#
# Targets are the names of fuzz/<name>_fuzzer.cc (imu_csv, calibration_yaml, ...). Each runs
# on a working corpus in $BUILD_DIR/fuzz-corpus/<name> seeded from fuzz/corpus/<name>; a crash,
# sanitizer report, leak, timeout (10 s per input) or out-of-memory (2 GB) leaves the input in
# $BUILD_DIR/fuzz-artifacts/<name>/ and fails the run. A summary with the executions of each
# target is printed at the end and written to $BUILD_DIR/fuzz-summary.txt.
#
# Environment: VIKD_BUILD_DIR (default build-fuzz), VIKD_JOBS (build jobs, default nproc),
# CXX (default clang++). Needs Debian's clang and libclang-rt-14-dev (libFuzzer).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
shift || true
BUILD_DIR=${VIKD_BUILD_DIR:-build-fuzz}
JOBS=${VIKD_JOBS:-$(nproc)}

if ! command -v "${CXX:-clang++}" >/dev/null; then
  echo "run_fuzzers.sh: ${CXX:-clang++} not found (apt-get install -y clang libclang-rt-14-dev)" >&2
  exit 2
fi
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER="${CXX:-clang++}" -DVIKD_BUILD_FUZZERS=ON \
  -DVIKD_BUILD_TESTS=OFF -DVIKD_BUILD_APPS=OFF -DVIKD_BUILD_BENCH=OFF \
  -DVIKD_BUILD_ROSBAG=OFF >/dev/null
cmake --build "$BUILD_DIR" -j"$JOBS" --target vikd_fuzzers

targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  for src in fuzz/*_fuzzer.cc; do
    name=$(basename "$src" _fuzzer.cc)
    targets+=("$name")
  done
fi

export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$(pwd)/fuzz/lsan_suppressions.txt:print_suppressions=0"
summary="$BUILD_DIR/fuzz-summary.txt"
printf '%-18s %8s %12s %10s %s\n' target seconds executions corpus result >"$summary"
failed=()
for name in "${targets[@]}"; do
  binary="$BUILD_DIR/fuzz/vikd_fuzz_$name"
  work="$BUILD_DIR/fuzz-corpus/$name"
  artifacts="$BUILD_DIR/fuzz-artifacts/$name/"
  log="$BUILD_DIR/fuzz-logs/$name.log"
  mkdir -p "$work" "$artifacts" "$(dirname "$log")"
  echo "== $name: ${SECONDS_PER_TARGET} s (log: $log)"
  rc=0
  "$binary" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 \
    -max_len=16384 -print_final_stats=1 -artifact_prefix="$artifacts" \
    "$work" "fuzz/corpus/$name" >"$log" 2>&1 || rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  corpus=$(find "$work" -type f | wc -l)
  result=ok
  if [[ $rc -ne 0 ]]; then
    result="FAILED (exit $rc; $(ls "$artifacts" | head -3 | tr '\n' ' '))"
    failed+=("$name")
    grep -E 'BUG:|ERROR: |runtime error|SUMMARY' "$log" | head -5 || true
  fi
  printf '%-18s %8s %12s %10s %s\n' "$name" "$SECONDS_PER_TARGET" "${execs:-?}" "$corpus" \
    "$result" >>"$summary"
done
cat "$summary"
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "run_fuzzers.sh: failures in: ${failed[*]} (inputs in $BUILD_DIR/fuzz-artifacts/)" >&2
  exit 1
fi

#!/usr/bin/env bash
# Builds vikd with AddressSanitizer + UndefinedBehaviorSanitizer and runs the test suite under
# them (docs/robustness.md "Fuzzing and sanitizers").
#
#   scripts/run_sanitizers.sh                  # the whole suite
#   scripts/run_sanitizers.sh 'io|evaluation'  # only these ctest labels (a ctest -L regex)
#
# Environment: VIKD_BUILD_DIR (default build-asan), VIKD_JOBS (parallel jobs, default nproc),
# CXX (default g++), VIKD_SANITIZE_APPS=0 (with labels: do not build the programs, whose tests
# then skip; the programs need every module). Any sanitizer report stops the test that hit it (halt_on_error), so the
# run fails on the first error of each test. Exit status: ctest's, or 1 when a target did not
# build (make keeps going with the others).
set -euo pipefail
cd "$(dirname "$0")/.."
LABELS=${1:-}
BUILD_DIR=${VIKD_BUILD_DIR:-build-asan}
JOBS=${VIKD_JOBS:-$(nproc)}
# Eigen picks its allocator by __SANITIZE_ADDRESS__: under ASan it stores an offset before each
# heap block (handmade_aligned_malloc), while the prebuilt libceres uses plain malloc. An Eigen
# matrix allocated in Ceres and freed in vikd (ceres::GradientChecker's results in the factor
# tests) is then a false heap-buffer-overflow. Keep Eigen's non-ASan choice: glibc's and ASan's
# malloc are 16-byte aligned on x86-64, all Eigen needs there.
SAN_FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
SAN_FLAGS+=" -DEIGEN_MALLOC_ALREADY_ALIGNED=1"
# GCC 12 reports -Wmaybe-uninitialized inside libstdc++'s std::regex once ASan instruments it (a
# known false positive of the sanitizer build; the Release build is warning-free), which -Werror
# turned into a build failure of vikd_system_tests. Keep it a warning here.
SAN_FLAGS+=" -Wno-error=maybe-uninitialized"

cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER="${CXX:-g++}" \
  -DCMAKE_CXX_FLAGS="$SAN_FLAGS" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DVIKD_BUILD_BENCH=OFF -DVIKD_BUILD_FUZZERS=OFF >/dev/null

# Test discovery (gtest_discover_tests) runs each test binary at build time, so the options
# below must already hold while building.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# Leaks inside third-party libraries that vikd cannot free (one-time global caches).
export LSAN_OPTIONS="suppressions=$(pwd)/scripts/lsan_suppressions.txt:print_suppressions=0"

# A target that does not build (another module's work in progress) must not hide the results of
# the others: make keeps going (-k), the failure is reported, and the run fails at the end.
build_rc=0
if [[ -z "$LABELS" ]]; then
  cmake --build "$BUILD_DIR" -j"$JOBS" -- -k || build_rc=$?
else
  # The test executables of the named labels (test/<label> builds vikd_<label>_tests), then the
  # programs that some tests run (they skip while a program is missing); in this order, so that
  # the cheap labels' tests are ready first.
  targets=()
  IFS='|' read -r -a names <<<"$LABELS"
  for name in "${names[@]}"; do
    [[ -d "test/$name" ]] && targets+=("vikd_${name}_tests")
  done
  if [[ "$LABELS" == *fuzz* ]]; then
    targets+=(vikd_fuzz_replay)
  fi
  if [[ "${VIKD_SANITIZE_APPS:-1}" != 0 ]]; then
    targets+=(vikd_run vikd_evaluate vikd_inspect vikd_simulate vikd_export_windows)
  fi
  cmake --build "$BUILD_DIR" -j"$JOBS" --target "${targets[@]}" -- -k || build_rc=$?
fi

# The packaging test builds a separate consumer project with its own (uninstrumented) flags
# against the installed static libraries, which cannot link instrumented objects; it checks the
# install, not vikd's code, and runs in the ordinary build.
ctest_args=(--test-dir "$BUILD_DIR" --output-on-failure -j"$JOBS" --timeout 3600 -LE packaging)
[[ -n "$LABELS" ]] && ctest_args+=(-L "$LABELS")
ctest_rc=0
ctest "${ctest_args[@]}" || ctest_rc=$?
if [[ $build_rc -ne 0 ]]; then
  echo "run_sanitizers.sh: some targets did not build (see above); their tests did not run" >&2
  exit 1
fi
exit $ctest_rc

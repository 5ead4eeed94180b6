#!/usr/bin/env bash
# Sets up a fresh machine (Debian packages), builds vikd and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
BUILD_DIR=${VIKD_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)"
rc=0
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)" --timeout 900 \
  --output-junit ctest_junit.xml || rc=$?
# Skips are listed with their reasons; one that needed ../shared fails the run when it exists.
"${VIKD_PYTHON:-/usr/bin/python3}" scripts/report_skips.py "$BUILD_DIR/ctest_junit.xml" \
  --shared-dir "$(cd .. && pwd)/shared" || rc=$((rc == 0 ? 1 : rc))
exit $rc

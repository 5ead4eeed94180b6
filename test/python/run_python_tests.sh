#!/usr/bin/env bash
# Runs the training-pipeline tests (test/python/test_*.py) with the Python that imports torch.
#
#   test/python/run_python_tests.sh [PYTHON] [SOURCE_DIR] [BUILD_DIR]
#
# PYTHON defaults to /usr/bin/python3 (Debian's, with python3-torch; the python3 first on PATH
# may lack torch). BUILD_DIR (default SOURCE_DIR/build) is searched for apps/vikd_export_windows
# and test/vikd_learning_tests; checks that need them are skipped when they are not built.
# Single threaded (torch.set_num_threads(1)) so it can run beside a build.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
python="${1:-/usr/bin/python3}"
source_dir="${2:-$(cd "$here/../.." && pwd)}"
build_dir="${3:-$source_dir/build}"
export VIKD_BUILD_DIR="$build_dir"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONDONTWRITEBYTECODE=1
if ! "$python" -c "import torch, numpy, yaml" 2>/dev/null; then
  echo "run_python_tests.sh: $python cannot import torch, numpy and yaml" >&2
  exit 1
fi
exec "$python" -m unittest discover -s "$here" -p "test_*.py" -v

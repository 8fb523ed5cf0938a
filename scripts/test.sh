#!/usr/bin/env bash
# The README's test command: installs dependencies and builds when needed, then runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
echo "[test] running the test suite"
ctest --test-dir "${BUILD_DIR:-build}" -j "${JOBS:-$(nproc)}" --output-on-failure

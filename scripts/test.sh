#!/usr/bin/env bash
# The README's test command: installs dependencies and builds when needed, runs every test, then
# the hardening checks (scripts/sanitize.sh: ASan+UBSan build and tests, ~60 s of fuzzing).
# LHMAP_SKIP_SANITIZE=1 skips the latter for a quick local run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
echo "[test] running the test suite"
ctest --test-dir "${BUILD_DIR:-build}" -j "${JOBS:-$(nproc)}" --output-on-failure
if [[ "${LHMAP_SKIP_SANITIZE:-0}" != 1 ]]; then
  bash scripts/sanitize.sh
fi

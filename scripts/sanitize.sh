#!/usr/bin/env bash
# Hardening checks (docs/development.md, "Sanitizers and fuzzing"): an AddressSanitizer +
# UndefinedBehaviorSanitizer build (clang) of the libraries and the tests that do not need
# LibTorch, run under the sanitizers, then every libFuzzer target for FUZZ_SECONDS each from its
# seed corpus in tests/fuzz/corpus (new inputs go to a scratch folder, findings to
# $BUILD_DIR/fuzz-findings and fail the run).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${SANITIZE_BUILD_DIR:-build-asan}
FUZZ_SECONDS=${FUZZ_SECONDS:-8}
JOBS=${JOBS:-$(nproc)}
bash scripts/install_deps.sh
mkdir -p "$BUILD_DIR"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DLHMAP_WITH_TORCH=OFF -DLHMAP_BUILD_BENCHMARKS=OFF -DLHMAP_SANITIZE=ON -DLHMAP_FUZZ=ON \
  > "$BUILD_DIR/configure.log" 2>&1 || { cat "$BUILD_DIR/configure.log" >&2; exit 1; }
echo "[sanitize] building the ASan+UBSan tree in $BUILD_DIR with $JOBS jobs"
cmake --build "$BUILD_DIR" -j "$JOBS"
echo "[sanitize] tests under ASan+UBSan (and each fuzz target over its corpus)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir "$BUILD_DIR" -j "$JOBS" --output-on-failure
echo "[sanitize] fuzzing each parser for ${FUZZ_SECONDS} s"
findings="$BUILD_DIR/fuzz-findings"
mkdir -p "$findings"
for target in "$BUILD_DIR"/tests/fuzz/fuzz_*; do
  name=$(basename "$target")
  # The checkpoint reader's corpus is replayed by ctest, but it is not fuzzed here: LibTorch 1.13's
  # unpickler itself crashes on some damaged archives (tests/fuzz/known_crashes, docs/development.md).
  [[ "$name" == fuzz_checkpoint ]] && continue
  scratch=$(mktemp -d)
  if ! "$target" -max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$findings/$name-" "$scratch" "tests/fuzz/corpus/${name#fuzz_}" \
      > "$findings/$name.log" 2>&1; then
    tail -40 "$findings/$name.log" >&2
    echo "[sanitize] $name found a failing input: $findings (fix it, then add the input to tests/fuzz/corpus/${name#fuzz_}/ so that ctest replays it)" >&2
    exit 1
  fi
  echo "[sanitize] $name: $(grep -o 'stat::number_of_executed_units: [0-9]*' "$findings/$name.log" || tail -1 "$findings/$name.log")"
  rm -rf "$scratch"
done
echo "[sanitize] done"

#!/usr/bin/env bash
# Hardening checks (docs/development.md, "Sanitizers and fuzzing"): an AddressSanitizer +
# UndefinedBehaviorSanitizer build (clang) of the libraries and the tests that do not need
# LibTorch, run under the sanitizers, then every libFuzzer target from its seed corpus in
# tests/fuzz/corpus for FUZZ_RUNS inputs with the fixed seed FUZZ_SEED (so that a CI run repeats
# what passed here), at most FUZZ_SECONDS each; new inputs go to a scratch folder, findings to
# $BUILD_DIR/fuzz-findings and fail the run. For a longer hunt: FUZZ_SEED=0 (random)
# FUZZ_RUNS=-1 (unbounded) FUZZ_SECONDS=600.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${SANITIZE_BUILD_DIR:-build-asan}
FUZZ_SECONDS=${FUZZ_SECONDS:-8}
FUZZ_RUNS=${FUZZ_RUNS:-20000}
FUZZ_SEED=${FUZZ_SEED:-1}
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
echo "[sanitize] fuzzing each parser: ${FUZZ_RUNS} inputs, seed ${FUZZ_SEED}, at most ${FUZZ_SECONDS} s"
findings="$BUILD_DIR/fuzz-findings"
mkdir -p "$findings"
for target in "$BUILD_DIR"/tests/fuzz/fuzz_*; do
  name=$(basename "$target")
  # LibTorch keeps allocations alive at exit: no leak checking for the checkpoint reader.
  leaks=1
  [[ "$name" == fuzz_checkpoint ]] && leaks=0
  scratch=$(mktemp -d)
  if ! ASAN_OPTIONS=detect_leaks=$leaks:abort_on_error=1 "$target" -seed="$FUZZ_SEED" \
      -runs="$FUZZ_RUNS" -max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2048 \
      -malloc_limit_mb=2048 -print_final_stats=1 \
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

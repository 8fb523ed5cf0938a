#!/usr/bin/env bash
# ctest: scripts/compare_runs.sh on hand-made errors CSVs whose answer is known, and its errors.
set -euo pipefail
SCRIPT=$1
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "compare_runs_test: $*" >&2; exit 1; }

# write_run FILE OFFSET: 5 frames x passes 0-1; pass 1 ends at 0.1 * (frame + 1) + OFFSET m.
write_run() {
  {
    echo "frame,pass,translation_error_m,rotation_error_deg,success"
    for f in 0 1 2 3 4; do
      echo "$f,0,2.0,9.0,1"
      awk -v f="$f" -v o="$2" 'BEGIN { printf "%d,1,%.4f,%.4f,1\n", f, 0.1 * (f + 1) + o, 0.5 }'
    done
  } > "$1"
}
write_run "$DIR/a1.csv" 0
write_run "$DIR/a2.csv" 0
write_run "$DIR/b1.csv" -0.01
write_run "$DIR/b2.csv" -0.01

# B ends 0.01 m lower on every run: the medians 0.3 and 0.29, every draw's difference -0.01.
out=$(bash "$SCRIPT" "$DIR/a1.csv" "$DIR/a2.csv" -- "$DIR/b1.csv" "$DIR/b2.csv")
echo "$out"
grep -qF '| 1 | 10 | 0.3000 | 0.2900 | -0.0100 | [-0.0100, -0.0100] | 100% |' <<< "$out" ||
  fail "expected pass 1 to read 0.3000 / 0.2900, -0.0100 in [-0.0100, -0.0100], B lower in 100%"
grep -qF '| initial | 10 | 2.0000 | 2.0000 | +0.0000 |' <<< "$out" || fail "expected the initial row"
out=$(bash "$SCRIPT" --rotation "$DIR/a1.csv" -- "$DIR/b1.csv")
grep -qF '| 1 | 5 | 0.5000 | 0.5000 | +0.0000 | [+0.0000, +0.0000] | 0% |' <<< "$out" ||
  fail "expected --rotation to compare the equal rotations: $out"

# expect_error MESSAGE ARGS...: the script exits 2 and its stderr holds MESSAGE.
expect_error() {
  local message=$1 rc=0
  shift
  bash "$SCRIPT" "$@" > /dev/null 2> "$DIR/err" || rc=$?
  [[ $rc -eq 2 ]] || fail "expected exit 2 for '$*', got $rc"
  grep -qF -- "$message" "$DIR/err" || fail "expected '$message' for '$*', got: $(cat "$DIR/err")"
}
expect_error "no errors CSV '$DIR/none.csv'" "$DIR/a1.csv" -- "$DIR/none.csv"
expect_error "A has 2 files and B 1" "$DIR/a1.csv" "$DIR/a2.csv" -- "$DIR/b1.csv"
expect_error "give the runs of A, then '--'" "$DIR/a1.csv"
head -6 "$DIR/b1.csv" > "$DIR/short.csv"
expect_error "do not hold the same passes and frames (5 only in the first" "$DIR/a1.csv" -- "$DIR/short.csv"
sed 's/^0,0,2.0/0,0,2.5/' "$DIR/b1.csv" > "$DIR/other_start.csv"
expect_error "must share its perturbations" "$DIR/a1.csv" -- "$DIR/other_start.csv"
printf 'frame,pass,translation_error_m\n0,x,1\n' > "$DIR/bad.csv"
expect_error "$DIR/bad.csv:2: expected numbers" "$DIR/bad.csv" -- "$DIR/bad.csv"
printf 'a,b\n' > "$DIR/foreign.csv"
expect_error "$DIR/foreign.csv: no column 'frame'" "$DIR/foreign.csv" -- "$DIR/a1.csv"
expect_error "--level takes a share" --level 5 "$DIR/a1.csv" -- "$DIR/b1.csv"
echo "compare_runs_test: passed"

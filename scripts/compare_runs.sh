#!/usr/bin/env bash
# Compares two sets of `lhmap evaluate` runs of the same frames and perturbations (docs/lhmap.md,
# "Nine seeds ..."): per pass, each set's median error, the difference of the medians (B - A)
# with a paired bootstrap interval, and the share of runs where B ends lower than A.
#
#   bash scripts/compare_runs.sh [--rotation] [--level P] A1.csv [A2.csv ...] -- B1.csv [B2.csv ...]
#
# Each argument is an errors CSV (hybrid_errors.csv, mlp_errors.csv) or the evaluate output folder
# holding hybrid_errors.csv. File i of A is paired with file i of B (the same perturbation seed);
# within a pair the runs are paired by frame, so both must hold the same frames and passes. The
# bootstrap draws the paired runs with replacement (BOOT draws, 2000; seeded by SEED, 1) and gives
# the central P interval (--level, 0.9) of the difference of the medians: an interval that holds
# 0 means these runs cannot tell the two apart. Medians are the lower middle value for an even
# count, as lhmap_ablation.sh's tables. Translation in metres unless --rotation (degrees).
set -euo pipefail
usage() {
  awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"
  exit 0
}
COLUMN=translation_error_m LEVEL=0.9 A=() B=() side=A
while (($#)); do
  case $1 in
    -h | --help) usage ;;
    --rotation) COLUMN=rotation_error_deg ;;
    --level)
      [[ $# -ge 2 && $2 =~ ^0\.[0-9]+$ ]] || {
        echo "compare_runs.sh: --level takes a share between 0 and 1 (e.g. 0.9), got '${2:-}'" >&2
        exit 2
      }
      LEVEL=$2
      shift ;;
    --) [[ $side == A ]] || { echo "compare_runs.sh: more than one '--'" >&2; exit 2; }
        side=B ;;
    -*) echo "compare_runs.sh: unknown option '$1' (--help)" >&2; exit 2 ;;
    *)
      f=$1
      [[ -d $f ]] && f=$f/hybrid_errors.csv
      [[ -f $f ]] || { echo "compare_runs.sh: no errors CSV '$f'" >&2; exit 2; }
      if [[ $side == A ]]; then A+=("$f"); else B+=("$f"); fi ;;
  esac
  shift
done
[[ ${#A[@]} -gt 0 && ${#B[@]} -gt 0 ]] || {
  echo "compare_runs.sh: give the runs of A, then '--', then those of B (--help)" >&2
  exit 2
}
[[ ${#A[@]} -eq ${#B[@]} ]] || {
  echo "compare_runs.sh: A has ${#A[@]} files and B ${#B[@]}: file i of each is one pair" >&2
  exit 2
}
command -v python3 > /dev/null || { echo "compare_runs.sh: needs python3" >&2; exit 2; }

python3 - "$COLUMN" "$LEVEL" "${BOOT:-2000}" "${SEED:-1}" "${#A[@]}" "${A[@]}" "${B[@]}" <<'PY'
import csv
import random
import sys

column, level, draws, seed, count = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
files_a, files_b = sys.argv[6:6 + count], sys.argv[6 + count:]


def fail(message):
    print(f"compare_runs.sh: {message}", file=sys.stderr)
    sys.exit(2)


def read_errors(path):
    """{(pass, frame): error} of one errors CSV."""
    with open(path, newline="") as stream:
        reader = csv.DictReader(stream)
        for key in ("frame", "pass", column):
            if key not in (reader.fieldnames or []):
                fail(f"{path}: no column '{key}' (expected an lhmap evaluate errors CSV)")
        errors = {}
        for line, row in enumerate(reader, start=2):
            try:
                errors[(int(row["pass"]), int(row["frame"]))] = float(row[column])
            except (TypeError, ValueError):
                fail(f"{path}:{line}: expected numbers in 'pass', 'frame' and '{column}'")
    if not errors:
        fail(f"{path}: no runs")
    return errors


def lower_median(values):
    ordered = sorted(values)
    return ordered[(len(ordered) - 1) // 2]


paired = {}  # pass -> [(a, b)]
for index, (path_a, path_b) in enumerate(zip(files_a, files_b)):
    a, b = read_errors(path_a), read_errors(path_b)
    if a.keys() != b.keys():
        fail(f"pair {index + 1}: {path_a} and {path_b} do not hold the same passes and frames "
             f"({len(a.keys() - b.keys())} only in the first, {len(b.keys() - a.keys())} only in the second)")
    for (pass_index, frame), value in a.items():
        if pass_index == 0 and abs(value - b[(pass_index, frame)]) > 1e-6:
            fail(f"pair {index + 1}: frame {frame} starts {value} off in {path_a} and "
                 f"{b[(pass_index, frame)]} in {path_b}: a pair must share its perturbations (seed)")
        paired.setdefault(pass_index, []).append((value, b[(pass_index, frame)]))

unit = "deg" if column == "rotation_error_deg" else "m"
rng = random.Random(seed)
tail = (1.0 - level) / 2.0
print(f"| pass | runs | median A ({unit}) | median B ({unit}) | B - A | {level:.0%} interval of B - A | B lower in |")
print("|---|---|---|---|---|---|---|")
for pass_index in sorted(paired):
    pairs = paired[pass_index]
    median_a = lower_median(a for a, _ in pairs)
    median_b = lower_median(b for _, b in pairs)
    differences = []
    for _ in range(draws):
        sample = [pairs[rng.randrange(len(pairs))] for _ in pairs]
        differences.append(lower_median(b for _, b in sample) - lower_median(a for a, _ in sample))
    differences.sort()
    low = differences[int(tail * (draws - 1))]
    high = differences[int(round((1.0 - tail) * (draws - 1)))]
    lower = sum(b < a for a, b in pairs) / len(pairs)
    label = "initial" if pass_index == 0 else str(pass_index)
    print(f"| {label} | {len(pairs)} | {median_a:.4f} | {median_b:.4f} | {median_b - median_a:+.4f} | "
          f"[{low:+.4f}, {high:+.4f}] | {lower:.0%} |")
PY

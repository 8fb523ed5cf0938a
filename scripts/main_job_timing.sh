#!/usr/bin/env bash
# The README's main job run RUNS times (default 3) for its timing (docs/development.md, "Where a
# frame's time goes"): each run starts when a short probe finds the shared host quiet, the
# network's pose-only pass (network_benchmark's BM_ForwardEncodedCpuPresetPoseOnly, 2 s) at most
# PROBE_MS (default 11.5) ms, or after MAX_PROBES (default 8) probes 45 s apart. Each run's report
# goes to OUT/run_K (default out/timing), and one line per run gives the hybrid's median times and
# its error after pass 3. The errors do not depend on the host; the times do, by up to 2x.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-3}
PROBE_MS=${PROBE_MS:-11.5}
MAX_PROBES=${MAX_PROBES:-8}
OUT=${OUT:-out/timing}
BUILD_DIR=${BUILD_DIR:-build}
bash scripts/build.sh
probe="$BUILD_DIR/benchmarks/network_benchmark"
[[ -x "$probe" ]] || { echo "main_job_timing: $probe is missing (LHMAP_BUILD_BENCHMARKS)" >&2; exit 1; }
mkdir -p "$OUT"
for ((run = 1; run <= RUNS; ++run)); do
  for ((tries = 1; ; ++tries)); do
    ms=$(OMP_NUM_THREADS=2 "$probe" --benchmark_filter=PoseOnly --benchmark_min_time=2 2>/dev/null |
      awk '/^BM_/ { print $2 }')
    echo "[timing] run $run, probe $tries: pose-only pass ${ms:-?} ms"
    if awk -v t="${ms:-1e9}" -v max="$PROBE_MS" 'BEGIN { exit !(t <= max) }' ||
      ((tries >= MAX_PROBES)); then
      break
    fi
    sleep 45
  done
  OUT_DEMO="$OUT/run_$run"
  OUT="$OUT_DEMO" bash scripts/demo.sh > "$OUT_DEMO.log" 2>&1 ||
    { echo "main_job_timing: the main job failed, see $OUT_DEMO.log" >&2; exit 1; }
  python3 - "$OUT_DEMO/eval/report.json" "$run" <<'PY'
import json, sys
hybrid = json.load(open(sys.argv[1]))["runs"][0]
t = {k: v["median"] for k, v in hybrid["time_ms"].items()}
last = hybrid["iterations"][-1]
print(f"[timing] run {sys.argv[2]}: total {t['total']:.1f} ms (pre-processing {t['preprocess']:.1f}, "
      f"network {t['network']:.1f}, solver {t['solver']:.1f}, edge alignment "
      f"{hybrid['edge_alignment_ms']['median']:.1f}); pass 3 {last['median_translation_m']:.3f} m / "
      f"{last['median_rotation_deg']:.2f} deg")
PY
done

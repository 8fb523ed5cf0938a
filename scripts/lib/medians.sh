# shellcheck shell=bash
# Shared by the evaluation scripts (source it): medians of lhmap evaluate's errors CSVs.

# pass_medians COL FILE...: one line "pass median count" per pass (0: the initial pose) of the
# errors CSVs' column COL (3: translation m, 4: rotation deg), the files' rows pooled.
pass_medians() {
  local col=$1
  shift
  awk -F, -v c="$col" 'FNR > 1 { print $2, $c }' "$@" | sort -k1,1n -k2,2g |
    awk '{ n[$1]++; v[$1, n[$1]] = $2 } END { for (q = 0; q in n; q++) print q, v[q, int((n[q] + 1) / 2)], n[q] }'
}

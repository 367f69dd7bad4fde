#!/usr/bin/env bash
# How far a paced run's committed time trails the wall clock (run.realtime), by mode: the lag
# figures of stats.json (virtual time units; paper.toml's time slice is 1 s) and the wall time
# against the paced span (gvt_reached / FACTOR, or the mission's end for a UAV run that ends
# early).
#   bench/realtime_lag.sh [UAVWARP] [REPS] [CONFIG] [FACTOR] [-- run options, e.g. --set K=V]
#   default: build/uavwarp 1 configs/paper.toml 50 (about 200 s of wall time per run)
# Prints one row per mode: median mean lag, median and largest maximum lag, median wall time.
set -euo pipefail
bin=${1:-build/uavwarp}
reps=${2:-1}
config=${3:-configs/paper.toml}
factor=${4:-50}
shift $(($# < 4 ? $# : 4))
[ $# -gt 0 ] && [ "$1" = "--" ] && shift
extra=("$@")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
modes=("sequential 1" "lockstep 2" "optimistic 2")
for rep in $(seq "$reps"); do
  for m in "${modes[@]}"; do
    set -- $m
    "$bin" run "$config" --mode "$1" --threads "$2" --realtime "$factor" \
      ${extra[@]+"${extra[@]}"} --quiet --out "$work/$1.$rep" --stats-json "$work/$1.$rep.json" \
      >/dev/null
  done
done
/usr/bin/python3 - "$work" "$reps" "$factor" <<'PY'
import json, statistics, sys
work, reps, factor = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
print(f"{'mode':<11} {'T':>2} {'lag_mean':>9} {'lag_max med':>11} {'lag_max top':>11} "
      f"{'wall s':>8} {'fingerprint':>17}")
for mode, t in (("sequential", 1), ("lockstep", 2), ("optimistic", 2)):
    runs = [json.load(open(f"{work}/{mode}.{r}.json")) for r in range(1, reps + 1)]
    prints = {r["fingerprint"] for r in runs}
    print(f"{mode:<11} {t:>2} {statistics.median(r['lag_mean'] for r in runs):>9.4f} "
          f"{statistics.median(r['lag_max'] for r in runs):>11.4f} "
          f"{max(r['lag_max'] for r in runs):>11.4f} "
          f"{statistics.median(r['wall_seconds'] for r in runs):>8.2f} {','.join(prints):>17}")
PY

#!/usr/bin/env bash
# What checkpoints cost: a scenario run without checkpoints and with one every EVERY of simulated
# time, repetitions interleaved (this machine's speed drifts), in each MODE:THREADS given.
#   bench/checkpoint_cost.sh [UAVWARP] [REPS] [CONFIG] [EVERY] [MODE:T ...] [-- run options]
#   (default: configs/large.toml, EVERY 50, sequential:1 optimistic:2; e.g.
#    bench/checkpoint_cost.sh build/uavwarp 3 configs/large.toml 50 -- --set run.end_time=1000)
# Prints per mode: median wall seconds without and with, checkpoints written, the time each one
# cost (the difference of the medians over their count), a checkpoint's size, and what that cost
# is as a share of run time at one checkpoint a minute of wall time. Wall time from stats.json
# (the kernel's: the model's twin excluded; metrics.mnt given, so there is none).
set -euo pipefail
bin=${1:-build/uavwarp}
reps=${2:-3}
config=${3:-configs/large.toml}
every=${4:-50}
shift $(($# < 4 ? $# : 4))
modes=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  modes+=("$1")
  shift
done
[ $# -gt 0 ] && shift  # the --
extra=("$@")
[ ${#modes[@]} -gt 0 ] || modes=(sequential:1 optimistic:2)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

run_one() {  # label rep mode threads [checkpoint options...]
  local label=$1 rep=$2 mode=$3 threads=$4
  shift 4
  rm -rf "$work/out"
  "$bin" run "$config" --mode "$mode" --threads "$threads" --set metrics.mnt=1000 \
    ${extra[@]+"${extra[@]}"} "$@" --quiet --out "$work/out" >/dev/null
  cp "$work/out/stats.json" "$work/$label.$rep.json"
  if [ -d "$work/out/checkpoints" ]; then
    ls "$work/out/checkpoints"/checkpoint-*.uwc | tail -1 | xargs stat -c %s >"$work/$label.size"
    ls "$work/out/checkpoints"/checkpoint-*.uwc | tail -1 |
      sed 's/.*checkpoint-0*\([0-9]*\)\.uwc/\1/' >"$work/$label.count"
  fi
}

for rep in $(seq "$reps"); do
  for m in "${modes[@]}"; do
    mode=${m%:*} t=${m#*:}
    run_one "plain-$m" "$rep" "$mode" "$t"
    run_one "ckpt-$m" "$rep" "$mode" "$t" --checkpoint-every "$every" --set checkpoint.keep=1
  done
done

python3 - "$work" "$reps" "${modes[@]}" <<'EOF'
import json, statistics, sys
work, reps, modes = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
def wall(label):
    return [json.load(open(f"{work}/{label}.{r}.json"))["wall_seconds"] for r in range(1, reps + 1)]
def fp(label):
    return {json.load(open(f"{work}/{label}.{r}.json"))["fingerprint"] for r in range(1, reps + 1)}
print(f"{'mode:T':<14}{'plain s':>9}{'ckpt s':>9}{'ckpts':>7}{'ms each':>9}{'size MB':>9}"
      f"{'@1/min':>8}  fingerprint")
for m in modes:
    a, b = statistics.median(wall(f"plain-{m}")), statistics.median(wall(f"ckpt-{m}"))
    n = int(open(f"{work}/ckpt-{m}.count").read())
    size = int(open(f"{work}/ckpt-{m}.size").read()) / 1e6
    each = (b - a) / n
    prints = fp(f"plain-{m}") | fp(f"ckpt-{m}")
    print(f"{m:<14}{a:>9.3f}{b:>9.3f}{n:>7}{each * 1e3:>9.1f}{size:>9.2f}"
          f"{100 * each / 60:>7.2f}%  {' '.join(sorted(prints))}")
EOF

#!/usr/bin/env bash
# Runs across processes against one process, by default on the PHOLD reference load
# (configs/phold.toml):
# sequential, optimistic 1 rank x 1 and x 2 threads, and R ranks x T threads under mpirun,
# repetitions interleaved (this machine's speed drifts). Kernel wall time from stats.json.
#   bench/mpi_phold.sh [UAVWARP] [REPS] [CONFIG] [RxT ...] [-- run options, e.g. --set K=V]
#   (default RxT: 2x1; RxTp: the same with a progress thread per process,
#   kernel.mpi_progress = "thread"; RxTb, RxTpb: LPs moving between the processes every
#   $UAVWARP_RANK_BALANCE_EVERY of virtual time, default 25, a sixteenth of PHOLD's run;
#   any config, e.g. configs/large.toml -- --set run.end_time=2000)
# Prints one row per configuration: median wall seconds, committed events/s, efficiency,
# x sequential (median of per-repetition ratios), bytes sent between processes per committed event.
set -euo pipefail
bin=${1:-build/uavwarp}
reps=${2:-5}
config=${3:-configs/phold.toml}
shift $(($# < 3 ? $# : 3))
layouts=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  layouts+=("$1")
  shift
done
[ $# -gt 0 ] && shift  # the --
extra=("$@")
[ ${#layouts[@]} -gt 0 ] || layouts=(2x1)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mpi=(mpirun --oversubscribe --allow-run-as-root --bind-to none)

run_one() {  # label rep command...
  local label=$1 rep=$2
  shift 2
  "$@" ${extra[@]+"${extra[@]}"} --quiet --stats-json "$work/$label.$rep.json" >/dev/null
}

for rep in $(seq "$reps"); do
  run_one seq "$rep" "$bin" run "$config" --mode sequential
  run_one 1x1 "$rep" "$bin" run "$config" --mode optimistic --threads 1
  run_one 1x2 "$rep" "$bin" run "$config" --mode optimistic --threads 2
  for l in "${layouts[@]}"; do
    r=${l%x*} t=${l#*x} progress=worker balance=0
    if [ "${t%b}" != "$t" ]; then t=${t%b} balance=${UAVWARP_RANK_BALANCE_EVERY:-25}; fi
    if [ "${t%p}" != "$t" ]; then t=${t%p} progress=thread; fi
    run_one "$l" "$rep" "${mpi[@]}" -np "$r" "$bin" run "$config" --mode optimistic --threads "$t" \
      --set "kernel.mpi_progress=\"$progress\"" --set "kernel.rank_balance_every=$balance"
  done
done

python3 - "$work" "$reps" 1x1 1x2 "${layouts[@]}" <<'PY'
import json, statistics, sys
work, reps, labels = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
def load(label, rep):
    return json.load(open(f"{work}/{label}.{rep}.json"))
seq = [load("seq", r) for r in range(1, reps + 1)]
fps = {s["fingerprint"] for s in seq}
print(f"{'layout':>8} {'wall_s':>8} {'Mev/s':>7} {'eff':>6} {'x_seq':>6} {'bytes/ev':>8} {'moves':>5}")
w = statistics.median(s["wall_seconds"] for s in seq)
print(f"{'seq':>8} {w:8.3f} {statistics.median(s['committed_events_per_second'] for s in seq)/1e6:7.2f} "
      f"{1.0:6.3f} {1.0:6.3f} {0:8.1f} {0:5d}")
for label in labels:
    runs = [load(label, r) for r in range(1, reps + 1)]
    fps |= {s["fingerprint"] for s in runs}
    ratio = statistics.median(seq[i]["wall_seconds"] / runs[i]["wall_seconds"] for i in range(reps))
    sent = [sum(p["bytes_sent"] for p in s.get("per_rank", [])) / s["events_committed"] for s in runs]
    print(f"{label:>8} {statistics.median(s['wall_seconds'] for s in runs):8.3f} "
          f"{statistics.median(s['committed_events_per_second'] for s in runs)/1e6:7.2f} "
          f"{statistics.median(s['efficiency'] for s in runs):6.3f} {ratio:6.3f} {statistics.median(sent):8.1f} "
          f"{statistics.median(s.get('rank_lp_moves', 0) for s in runs):5.0f}")
print("fingerprints:", ", ".join(sorted(fps)), "(identical)" if len(fps) == 1 else "DIFFER")
sys.exit(0 if len(fps) == 1 else 1)
PY

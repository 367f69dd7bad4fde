#!/usr/bin/env bash
# Checkpoints across processes: a run under mpirun with --checkpoint-every, and a run resumed from
# a checkpoint taken with R processes by R, another count, or one process (and the other way
# round), give the fingerprint, message log and output files of one uninterrupted process.
#   checkpoints.sh UAVWARP PHOLD_CONFIG SMALL_CONFIG
# UAVWARP_KILL_CYCLES (default 3): how many runs are killed with SIGKILL at a random moment.
# UAVWARP_CHECKPOINTS_QUICK=1 (the sanitizer builds): one case of each kind.
set -euo pipefail
quick=${UAVWARP_CHECKPOINTS_QUICK:-0}
bin=$1 phold=$2 small=$3
mpi=(mpirun --oversubscribe --allow-run-as-root)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
status=0
fail() {
  echo "FAIL: $*"
  status=1
}

# same NAME REF DIR: DIR (and DIR.log) hold what REF (and REF.log) hold.
same() {
  python3 - "$@" <<'PY' || fail "$1"
import json, os, sys
name, ref, got = sys.argv[1:4]
a, b = json.load(open(f"{ref}/stats.json")), json.load(open(f"{got}/stats.json"))
bad = []
for k in ("fingerprint", "events_committed", "status"):
    if a[k] != b[k]:
        bad.append(f"{k}: {b[k]} against {a[k]}")
if open(f"{ref}.log", "rb").read() != open(f"{got}.log", "rb").read():
    bad.append("the committed message logs differ")
for f in sorted(os.listdir(ref)):
    if f in ("stats.json", "summary.json"):  # kernel statistics: wall times, ranks, rollbacks
        continue
    p = f"{got}/{f}"
    if not os.path.exists(p) or open(p, "rb").read() != open(f"{ref}/{f}", "rb").read():
        bad.append(f"output file {f} differs")
print(f"{name}: {'ok' if not bad else 'DIFFERENT'}: fingerprint {b['fingerprint']}, "
      f"ranks {b.get('ranks')}, rollbacks {b['rollbacks']}")
if bad:
    print("\n".join(bad))
    sys.exit(1)
PY
}

# A copy of the checkpointed run DIR as a run killed after its middle checkpoint: the newer ones
# and the result files gone, the output files holding more than that checkpoint knows.
killed_copy() {
  local from=$1 to=$2 n
  cp -r "$from" "$to"
  cp "$from.log" "$to.log"
  rm -f "$to/stats.json" "$to/summary.json" "$to/metrics.json"
  n=$(ls "$to"/checkpoints/checkpoint-*.uwc | wc -l)
  ls "$to"/checkpoints/checkpoint-*.uwc | sort | tail -n +$((n / 2 + 1)) | xargs rm -f
  python3 - "$to" <<'PY'
import json, os, sys
d = os.path.abspath(sys.argv[1])
p = f"{d}/checkpoints/run.json"
m = json.load(open(p))
m["out_dir"], m["message_log"] = d, d + ".log"
json.dump(m, open(p, "w"))
PY
}

# run NAME RANKS ARGS...: uavwarp under mpirun with RANKS processes (0: without mpirun).
launch() {
  local ranks=$1
  shift
  if [ "$ranks" -eq 0 ]; then "$bin" "$@"; else "${mpi[@]}" -np "$ranks" "$bin" "$@"; fi
}

# --- PHOLD, with its trace file: 2 processes in segments, then resumed by 3, by 1 and by none.
P=(--set run.end_time=40 --set phold.actors=1024 --set phold.trace=true)
"$bin" run "$phold" --mode sequential --quiet --out "$work/p" --message-log "$work/p.log" "${P[@]}"
launch 2 run "$phold" --mode optimistic --threads 1 --lps 8 --quiet --out "$work/p2" \
  --message-log "$work/p2.log" --checkpoint-every 7 --set checkpoint.keep=100 "${P[@]}"
same "phold, 2 processes, checkpoint every 7" "$work/p" "$work/p2"
n=$(ls "$work"/p2/checkpoints/checkpoint-*.uwc | wc -l)
[ "$n" -eq 5 ] || fail "phold, 2 processes: $n checkpoints (at 7, 14, ... 35), expected 5"
resumers=(3 1 0)
[ "$quick" = 1 ] && resumers=(3)
for r in "${resumers[@]}"; do
  killed_copy "$work/p2" "$work/p2r$r"
  launch "$r" resume "$work/p2r$r" --threads 2 --lps 12 --quiet
  same "phold, taken by 2 processes, resumed by $r" "$work/p" "$work/p2r$r"
done
# A checkpoint of one process (lock-step), resumed by 2.
"$bin" run "$phold" --mode lockstep --threads 2 --quiet --out "$work/p0" \
  --message-log "$work/p0.log" --checkpoint-every 7 --set checkpoint.keep=100 "${P[@]}"
killed_copy "$work/p0" "$work/p0r2"
launch 2 resume "$work/p0r2" --mode optimistic --threads 1 --lps 8 --quiet
same "phold, taken by 1 process (lock-step), resumed by 2" "$work/p" "$work/p0r2"

# --- The UAV model, unbounded optimism (rollbacks across processes): 2 processes of 2 threads,
# then resumed by 3 of 1.
U=(--set 'uav.strategy="sharing"' --set kernel.window=0)
"$bin" run "$small" --mode sequential --quiet --out "$work/u" --message-log "$work/u.log" "${U[@]}"
launch 2 run "$small" --mode optimistic --threads 2 --lps 8 --quiet --out "$work/u2" \
  --message-log "$work/u2.log" --checkpoint-every 100 --set checkpoint.keep=100 "${U[@]}"
same "small, 2x2, checkpoint every 100" "$work/u" "$work/u2"
killed_copy "$work/u2" "$work/u2r3"
launch 3 resume "$work/u2r3" --threads 1 --lps 12 --quiet
same "small, taken by 2 processes, resumed by 3" "$work/u" "$work/u2r3"

# --- phold.toml (about 2 s under mpirun here) stopped by a signal, then killed at random moments.
# A quarter of it in the sanitizer builds, which run it about ten times slower.
K=()
[ "$quick" = 1 ] && K=(--set run.end_time=100)
"$bin" run "$phold" --mode sequential --quiet --out "$work/k" --message-log "$work/k.log" "${K[@]}"

# SIGTERM to one process (each rank in turn): every process stops at a cut they agree on, rank 0
# writes a checkpoint there and stats.json says interrupted; mpirun passes on rank 0's 143.
victims=(0 1)
[ "$quick" = 1 ] && victims=(1)
for victim in "${victims[@]}"; do
  d="$work/t$victim"
  "${mpi[@]}" -np 2 "$bin" run "$phold" --mode optimistic --threads 1 --quiet --out "$d" \
    --message-log "$d.log" --checkpoint-every 20 "${K[@]}" >"$d.txt" 2>&1 &
  launcher=$!
  sleep 1
  pid=$(pgrep -P "$launcher" -f "uavwarp run" | sort -n | sed -n "$((victim + 1))p")
  kill -TERM "$pid"
  rc=0
  wait "$launcher" || rc=$?
  if [ -f "$d/stats.json" ] && grep -q '"status": "complete"' "$d/stats.json"; then
    echo "SIGTERM to rank $victim: the run had finished"
  else
    [ "$rc" -eq 143 ] || fail "SIGTERM to rank $victim: mpirun exit $rc, expected 143: $(cat "$d.txt")"
    grep -q '"status": "interrupted"' "$d/stats.json" || fail "SIGTERM to rank $victim: stats.json"
    want="interrupted (SIGTERM)"
    [ "$victim" -eq 0 ] || want="interrupted (a signal to another process of the run)"
    grep -qF "$want" "$d.txt" || fail "SIGTERM to rank $victim: no '$want': $(cat "$d.txt")"
    grep -q "continue with: uavwarp resume" "$d.txt" || fail "SIGTERM to rank $victim: no resume command"
    launch 3 resume "$d" --quiet
  fi
  same "phold, SIGTERM to rank $victim, resumed by 3" "$work/k" "$d"
done

# Without checkpoints, SIGTERM to one rank ends every rank at the agreed cut too: stats.json says
# interrupted at gvt_reached, and the trace and message log are those of a run to that time.
d="$work/n"
"${mpi[@]}" -np 2 "$bin" run "$phold" --mode optimistic --threads 1 --quiet --out "$d" \
  --message-log "$d.log" --set phold.trace=true "${K[@]}" >"$d.txt" 2>&1 &
launcher=$!
sleep 1
kill -TERM "$(pgrep -P "$launcher" -f "uavwarp run" | sort -n | tail -1)"
rc=0
wait "$launcher" || rc=$?
if grep -q '"status": "interrupted"' "$d/stats.json" 2>/dev/null; then
  [ "$rc" -eq 143 ] || fail "SIGTERM without checkpoints: mpirun exit $rc, expected 143"
  at=$(python3 -c "import json, sys; print(repr(json.load(open(sys.argv[1]))['gvt_reached']))" "$d/stats.json")
  "$bin" run "$phold" --mode sequential --quiet --out "$work/n1" --message-log "$work/n1.log" \
    --set phold.trace=true "${K[@]}" --set run.end_time="$at"
  cmp -s "$d/phold-trace.csv" "$work/n1/phold-trace.csv" || fail "SIGTERM without checkpoints: trace"
  cmp -s "$d.log" "$work/n1.log" || fail "SIGTERM without checkpoints: message log"
  echo "SIGTERM without checkpoints: stopped at $at, trace and log those of a run to it"
else
  fail "SIGTERM without checkpoints: no interrupted stats.json (exit $rc): $(cat "$d.txt")"
fi

# Ctrl-C to mpirun: it passes SIGTERM to every rank a second later and SIGKILL one more second
# on, so the run stops cleanly if it can within that second, and is resumable either way.
if [ "$quick" != 1 ]; then
  d="$work/c"
  "${mpi[@]}" -np 2 "$bin" run "$phold" --mode optimistic --threads 1 --quiet --out "$d" \
    --message-log "$d.log" --checkpoint-every 20 "${K[@]}" >"$d.txt" 2>&1 &
  launcher=$!
  sleep 1
  kill -INT "$launcher"
  wait "$launcher" || true
  if grep -q '"status": "interrupted"' "$d/stats.json" 2>/dev/null; then
    echo "Ctrl-C to mpirun: stopped cleanly at $(grep -o '"gvt_reached": [0-9.e+-]*' "$d/stats.json")"
  else
    echo "Ctrl-C to mpirun: ended by mpirun before the cut"
  fi
  [ -f "$d/stats.json" ] && grep -q '"status": "complete"' "$d/stats.json" || launch 2 resume "$d" --quiet
  same "phold, Ctrl-C to mpirun, resumed by 2" "$work/k" "$d"
fi

# SIGKILL of every process of the run at a random moment, then a resume by another count.
counts=(2 3 0 1)
for i in $(seq "${UAVWARP_KILL_CYCLES:-3}"); do
  d="$work/k$i"
  "${mpi[@]}" -np 2 "$bin" run "$phold" --mode optimistic --threads 1 --quiet --out "$d" \
    --message-log "$d.log" --checkpoint-every 20 "${K[@]}" >"$d.txt" 2>&1 &
  launcher=$!
  sleep "$(python3 -c "import random; print(round(random.uniform(0.4, 2.0), 2))")"
  # Open MPI starts each rank in a session of its own: kill them, then the launcher.
  for p in $(pgrep -P "$launcher" -f "uavwarp run" || true); do kill -9 "$p" 2>/dev/null || true; done
  kill -9 "$launcher" 2>/dev/null || true
  wait "$launcher" 2>/dev/null || true
  r=${counts[$(((i - 1) % ${#counts[@]}))]}
  if [ -f "$d/stats.json" ]; then
    echo "kill $i: the run had finished"
  elif ls "$d"/checkpoints/checkpoint-*.uwc >/dev/null 2>&1; then
    echo "kill $i: resuming from $(ls "$d"/checkpoints/checkpoint-*.uwc | sort | tail -1 | xargs basename) by $r"
    launch "$r" resume "$d" --threads 1 --lps 8 --quiet
  else
    echo "kill $i: killed before its first checkpoint; run again"
    launch 2 run "$phold" --mode optimistic --threads 1 --quiet --out "$d" --message-log "$d.log" \
      --checkpoint-every 20 "${K[@]}"
  fi
  same "phold, killed $i" "$work/k" "$d"
done
exit $status

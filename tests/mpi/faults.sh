#!/usr/bin/env bash
# Runs across processes that must fail, and how: every process ends, with a non-zero exit and a
# message that says why, never a hang.
#   faults.sh UAVWARP CONFIG
set -uo pipefail
bin=$1 config=$2
mpi=(mpirun --oversubscribe --allow-run-as-root)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
status=0
fail() { echo "FAIL: $*"; status=1; }

# Lock-step mode runs in one process: a clear refusal, on every process, before anything runs.
timeout 60 "${mpi[@]}" -np 2 "$bin" run "$config" --mode lockstep --threads 1 --quiet \
  --out "$work/ls" >"$work/ls.txt" 2>&1
rc=$?
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] || fail "lockstep across 2 processes: exit $rc"
grep -q "needs optimistic mode" "$work/ls.txt" || fail "lockstep: no message: $(cat "$work/ls.txt")"
[ ! -e "$work/ls" ] || fail "lockstep: the output directory was created"

# Processes that read different configurations (here: seeds) stop at start-up, every one with
# exit 2, and create nothing.
timeout 60 "${mpi[@]}" -np 1 "$bin" run "$config" --mode optimistic --seed 1 --quiet --out "$work/cfg" \
  : -np 1 "$bin" run "$config" --mode optimistic --seed 2 --quiet --out "$work/cfg" >"$work/cfg.txt" 2>&1
rc=$?
[ "$rc" -eq 2 ] || fail "different configurations: exit $rc (expected 2): $(cat "$work/cfg.txt")"
[ "$(grep -c "do not agree on the configuration" "$work/cfg.txt")" -eq 2 ] ||
  fail "different configurations: not every process said why: $(cat "$work/cfg.txt")"
[ ! -e "$work/cfg" ] || fail "different configurations: the output directory was created"

# One of two processes is sent SIGNAL two seconds into a long run; the run must end on the other
# within 30 s with a non-zero exit (and, when given, print EXPECT).
#   stop_one WHAT SIGNAL EXPECT [run options ...]
stop_one() {
  local what=$1 sig=$2 expect=$3
  shift 3
  "${mpi[@]}" -np 2 "$bin" run "$config" --mode optimistic --threads 1 --quiet \
    --set run.end_time=100000 "$@" >"$work/$what.txt" 2>&1 &
  local launcher=$! victim="" start rc
  for _ in $(seq 100); do
    victim=$(pgrep -P "$launcher" -f "uavwarp run" | tail -1)
    [ -n "$victim" ] && break
    sleep 0.1
  done
  if [ -z "$victim" ]; then
    fail "$what: could not find the ranks of mpirun $launcher"
    kill -9 "$launcher" 2>/dev/null
    return
  fi
  sleep 2
  kill "-$sig" "$victim"
  start=$(date +%s)
  for _ in $(seq 300); do
    kill -0 "$launcher" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$launcher" 2>/dev/null; then
    fail "$what: the run was still going 30 s after rank $victim got SIG$sig"
    pkill -9 -P "$launcher"
    kill -9 "$launcher"
  else
    wait "$launcher"
    rc=$?
    echo "$what: mpirun ended $(($(date +%s) - start)) s after SIG$sig to one rank, exit $rc"
    [ "$rc" -ne 0 ] || fail "$what: mpirun exited 0"
    [ -z "$expect" ] || grep -q "$expect" "$work/$what.txt" ||
      fail "$what: no message '$expect': $(cat "$work/$what.txt")"
  fi
  kill -CONT "$victim" 2>/dev/null
  kill -9 "$victim" 2>/dev/null
}

# A process killed mid-run: Open MPI's launcher ends the others.
stop_one killed KILL ""
# A process that stops answering: the others see GVT stand still and end the run after
# kernel.watchdog_seconds rather than wait forever.
stop_one stopped STOP "no GVT progress for 3 s" --set kernel.watchdog_seconds=3
exit $status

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

# A process killed mid-run ends the others within seconds, with a non-zero exit.
"${mpi[@]}" -np 2 "$bin" run "$config" --mode optimistic --threads 1 --quiet \
  --set run.end_time=100000 >"$work/kill.txt" 2>&1 &
launcher=$!
victim=""
for _ in $(seq 100); do
  victim=$(pgrep -P "$launcher" -f "uavwarp run" | tail -1)
  [ -n "$victim" ] && break
  sleep 0.1
done
if [ -z "$victim" ]; then
  fail "killed process: could not find the ranks of mpirun $launcher"
  kill -9 "$launcher" 2>/dev/null
else
  sleep 2
  kill -9 "$victim"
  start=$(date +%s)
  for _ in $(seq 300); do
    kill -0 "$launcher" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$launcher" 2>/dev/null; then
    fail "killed process: the run was still going 30 s after rank $victim was killed"
    pkill -9 -P "$launcher"
    kill -9 "$launcher"
  else
    wait "$launcher"
    rc=$?
    echo "killed one process: mpirun ended after $(($(date +%s) - start)) s with exit $rc"
    [ "$rc" -ne 0 ] || fail "killed process: mpirun exited 0"
  fi
fi
# A process that stops answering (SIGSTOP): the others see GVT stand still and end the run
# after kernel.watchdog_seconds, with a non-zero exit, rather than wait forever.
"${mpi[@]}" -np 2 "$bin" run "$config" --mode optimistic --threads 1 --quiet \
  --set run.end_time=100000 --set kernel.watchdog_seconds=3 >"$work/stop.txt" 2>&1 &
launcher=$!
victim=""
for _ in $(seq 100); do
  victim=$(pgrep -P "$launcher" -f "uavwarp run" | tail -1)
  [ -n "$victim" ] && break
  sleep 0.1
done
if [ -z "$victim" ]; then
  fail "stopped process: could not find the ranks of mpirun $launcher"
  kill -9 "$launcher" 2>/dev/null
else
  sleep 2
  kill -STOP "$victim"
  start=$(date +%s)
  for _ in $(seq 300); do
    kill -0 "$launcher" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$launcher" 2>/dev/null; then
    fail "stopped process: the run was still going 30 s after rank $victim was stopped"
    kill -CONT "$victim" 2>/dev/null
    pkill -9 -P "$launcher"
    kill -9 "$launcher"
  else
    wait "$launcher"
    rc=$?
    echo "stopped one process: mpirun ended after $(($(date +%s) - start)) s with exit $rc"
    [ "$rc" -ne 0 ] || fail "stopped process: mpirun exited 0"
    grep -q "no GVT progress for 3 s" "$work/stop.txt" || fail "stopped process: no watchdog message: $(cat "$work/stop.txt")"
  fi
  kill -CONT "$victim" 2>/dev/null
  kill -9 "$victim" 2>/dev/null
fi
exit $status

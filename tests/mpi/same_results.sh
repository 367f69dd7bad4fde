#!/usr/bin/env bash
# A run across processes gives what one process gives: runs CONFIG sequentially in one process,
# then optimistically under mpirun with RANKS processes of THREADS workers and LPS LPs, and
# compares the fingerprint, the committed message log and every output file; checks that events
# and anti-messages did cross between the processes and that rollbacks happened (and, with
# UAVWARP_EXPECT_RANK_MOVES=1, that LPs moved between the processes).
#   same_results.sh UAVWARP CONFIG RANKS THREADS LPS [run options, e.g. --set KEY=VALUE ...]
set -euo pipefail
bin=$1 config=$2 ranks=$3 threads=$4 lps=$5
shift 5
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$bin" run "$config" --mode sequential --quiet --out "$work/one" --message-log "$work/one.log" "$@"
mpirun --oversubscribe --allow-run-as-root -np "$ranks" "$bin" run "$config" --mode optimistic \
  --threads "$threads" --lps "$lps" --quiet --out "$work/many" --message-log "$work/many.log" \
  --profile "$work/many.profile.csv" "$@"

python3 - "$work" "$ranks" "$threads" "$*" <<'PY'
import csv, json, os, sys
work, ranks, threads, options = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
one = json.load(open(f"{work}/one/stats.json"))
many = json.load(open(f"{work}/many/stats.json"))
fail = []
if one["fingerprint"] != many["fingerprint"]:
    fail.append(f"fingerprint {many['fingerprint']} across {ranks} processes, {one['fingerprint']} in one")
if one["events_committed"] != many["events_committed"]:
    fail.append(f"events committed {many['events_committed']} vs {one['events_committed']}")
if many["ranks"] != ranks:
    fail.append(f"stats.json says ranks {many['ranks']}, expected {ranks}")
if open(f"{work}/one.log", "rb").read() != open(f"{work}/many.log", "rb").read():
    fail.append("the committed message logs differ")
skip = {"stats.json", "summary.json"}  # kernel statistics: wall times, ranks, rollbacks
# (a checkpointed run's checkpoints/ folder: tests/mpi/checkpoints.sh compares those)
files = sorted(f for f in os.listdir(f"{work}/one")
               if f not in skip and os.path.isfile(f"{work}/one/{f}"))
for f in files:
    a = open(f"{work}/one/{f}", "rb").read()
    p = f"{work}/many/{f}"
    if not os.path.exists(p) or open(p, "rb").read() != a:
        fail.append(f"output file {f} differs")
if ranks > 1:
    progress = "thread" if 'kernel.mpi_progress="thread"' in options else "worker"
    if many.get("mpi_progress") != progress:
        fail.append(f"stats.json says mpi_progress {many.get('mpi_progress')}, expected {progress}")
    per = many.get("per_rank", [])
    if len(per) != ranks:
        fail.append(f"per_rank has {len(per)} entries")
    elif not all(r["messages_sent"] > 0 and r["messages_received"] > 0 for r in per):
        fail.append("some process sent or received no events: " + json.dumps(per))
    crossing_antis = sum(r["anti_messages_sent"] for r in per)
    print(f"{ranks} processes: fingerprint {many['fingerprint']}, {len(files)} output files equal, "
          f"rollbacks {many['rollbacks']}, anti-messages {many['anti_messages']} "
          f"({crossing_antis} to other processes), messages between processes "
          f"{sum(r['messages_sent'] for r in per)}")
    if os.environ.get("UAVWARP_EXPECT_ROLLBACKS", "1") == "1" and (many["rollbacks"] == 0 or crossing_antis == 0):
        fail.append("no rollback, or no anti-message between processes: the test proves nothing")
    if os.environ.get("UAVWARP_EXPECT_RANK_MOVES") == "1" and many.get("rank_lp_moves", 0) == 0:
        fail.append("no LP moved between processes: the test proves nothing")
    print(f"LPs moved between processes: {many.get('rank_lp_moves')}")
# The profile has rows of every worker of every process, by global worker number, and of every LP.
rows = list(csv.DictReader(open(f"{work}/many.profile.csv")))
workers = {int(r["worker"]) for r in rows if r["kind"] == "worker"}
if workers != set(range(ranks * many["threads"])):
    fail.append(f"profile: worker rows {sorted(workers)}, expected 0..{ranks * many['threads'] - 1}")
if {int(r["id"]) for r in rows if r["kind"] == "lp"} != set(range(many["lps"])):
    fail.append("profile: not every LP has rows")
if fail:
    print("\n".join(fail))
    sys.exit(1)
PY

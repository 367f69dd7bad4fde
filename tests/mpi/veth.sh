#!/usr/bin/env bash
# A run across two ranks over a real network stack: each rank in its own network namespace, the
# two joined by a veth pair, talking TCP only (--mca btl tcp,self), launched by mpirun through an
# rsh agent that enters the namespace instead of ssh-ing to a host. The fingerprint must be the
# one-process run's. Skipped (exit 77) where namespaces cannot be made (not root, no CAP_NET_ADMIN).
#   veth.sh UAVWARP CONFIG [run options ...]
set -uo pipefail
bin=$(readlink -f "$1") config=$(readlink -f "$2")
shift 2
tag=uw$$
a=${tag}a b=${tag}b
work=$(mktemp -d)
cleanup() {
  ip netns del "$a" 2>/dev/null
  ip netns del "$b" 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT
if ! ip netns add "$a" 2>/dev/null || ! ip netns add "$b" 2>/dev/null; then
  echo "SKIPPED: cannot create network namespaces here (needs root and CAP_NET_ADMIN)"
  exit 77
fi
if ! ip link add "${tag}va" type veth peer name "${tag}vb" 2>/dev/null; then
  echo "SKIPPED: cannot create a veth pair here"
  exit 77
fi
set -e
ip link set "${tag}va" netns "$a"
ip link set "${tag}vb" netns "$b"
ip -n "$a" addr add 10.77.0.1/24 dev "${tag}va"
ip -n "$b" addr add 10.77.0.2/24 dev "${tag}vb"
for ns in "$a" "$b"; do ip -n "$ns" link set lo up; done
ip -n "$a" link set "${tag}va" up
ip -n "$b" link set "${tag}vb" up

# The rsh agent: "agent HOST COMMAND..." runs COMMAND in HOST's namespace, as ssh would on HOST.
cat >"$work/agent" <<AGENT
#!/bin/sh
host=\$1; shift
case \$host in 10.77.0.1) ns=$a ;; 10.77.0.2) ns=$b ;; *) echo "agent: unknown host \$host" >&2; exit 1 ;; esac
exec ip netns exec \$ns /bin/sh -c "\$*"
AGENT
chmod +x "$work/agent"
set +e

"$bin" run "$config" --mode sequential --quiet --stats-json "$work/one.json" "$@"
timeout 300 ip netns exec "$a" mpirun --allow-run-as-root --oversubscribe \
  --mca plm_rsh_agent "$work/agent" --host 10.77.0.1,10.77.0.2 -np 2 --map-by node \
  --mca btl tcp,self --mca btl_tcp_if_include 10.77.0.0/24 --mca oob_tcp_if_include 10.77.0.0/24 \
  -x PATH -x LD_LIBRARY_PATH \
  "$bin" run "$config" --mode optimistic --threads 1 --quiet --stats-json "$work/two.json" "$@" \
  >"$work/mpirun.txt" 2>&1
rc=$?
if [ $rc -ne 0 ]; then
  echo "FAIL: mpirun over the veth pair exited $rc"
  cat "$work/mpirun.txt"
  exit 1
fi
python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
one, two = (json.load(open(f"{w}/{n}.json")) for n in ("one", "two"))
per = two.get("per_rank", [])
print(f"over TCP between two namespaces: fingerprint {two['fingerprint']} (one process: "
      f"{one['fingerprint']}), {sum(r['messages_sent'] for r in per)} events and "
      f"{sum(r['bytes_sent'] for r in per)} bytes between the ranks, {two['rollbacks']} rollbacks")
ok = one["fingerprint"] == two["fingerprint"] and two["ranks"] == 2 and all(r["messages_sent"] > 0 for r in per)
sys.exit(0 if ok else 1)
PY

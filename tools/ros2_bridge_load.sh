#!/usr/bin/env bash
# The ROS 2 bridge's effect on armd's loop, in one run: armsim and armd (as the
# tests start them: no real-time priority, no mlock) on an instance of their
# own; the loop's ticks and missed deadlines from `armctl status --json` over
# PERIOD seconds without the bridge, then over PERIOD seconds with armros2 and
# the Cyclone DDS peer subscribed to /joint_states and /tf, then without again.
# Prints one line per period, the CPU the bridge and the peer took, and the
# machine's load; asserts nothing. With RT=1 armd runs with its own defaults
# (SCHED_FIFO and mlock: root or CAP_SYS_NICE) instead.
#   tools/ros2_bridge_load.sh [PERIOD_S] [PROFILE_DIR]   (default 30, target/debug)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
period="${1:-30}"
bin="${2:-$here/target/debug}"
python="$(INCHWORM_PYTHON_VENV="$here/target/python-venv-dds" INCHWORM_PYTHON_REQUIREMENTS="$here/tests/python/requirements-dds.txt" bash "$here/tests/python/venv.sh")"
instance="ros2load$$"
domain=$((1 + $$ % 200))
out="$(mktemp -d)"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; rm -rf "$out"; }
trap cleanup EXIT
"$bin/armsim" --instance "$instance" >/dev/null 2>&1 & pids+=($!)
if [ "${RT:-0}" = 1 ]; then rt=(); else rt=(--rt-priority 0 --no-mlock); fi
"$bin/armd" --instance "$instance" --out "$out" "${rt[@]}" >/dev/null 2>&1 & pids+=($!)
for _ in $(seq 100); do
  "$bin/armctl" --instance "$instance" status --json >/dev/null 2>&1 && break
  sleep 0.2
done
figures() { "$bin/armctl" --instance "$instance" status --json | "$python" -c 'import json,sys; s=json.load(sys.stdin); print(s["tick"], s["missed_deadlines"])'; }
measure() {
  read -r t0 m0 < <(figures)
  sleep "$period"
  read -r t1 m1 < <(figures)
  awk -v n="$1" -v t=$((t1 - t0)) -v m=$((m1 - m0)) \
    'BEGIN { printf "%-16s ticks %7d  missed %5d  per 1000 ticks %.2f\n", n, t, m, (t ? 1000 * m / t : 0) }'
}
echo "load before: $(uptime)"
measure "without bridge"
"$bin/armros2" --instance "$instance" --domain-id "$domain" --loopback-only >/dev/null 2>&1 & bridge=$!; pids+=($bridge)
"$python" "$here/tests/python/ros2_peer.py" --domain "$domain" --listen "$((period + 10))" >"$out/peer.json" 2>&1 & peer=$!; pids+=($peer)
sleep 5
measure "with bridge"
cpu() { awk '{ printf "%.1f", ($14 + $15) / '"$(getconf CLK_TCK)"' }' "/proc/$1/stat"; }
echo "cpu seconds: armros2 $(cpu "$bridge"), peer $(cpu "$peer"), armd $(cpu "${pids[1]}")"
wait "$peer" || true
kill "$bridge"
echo "peer received: $(cat "$out/peer.json")"
measure "without again"
echo "load after: $(uptime)"

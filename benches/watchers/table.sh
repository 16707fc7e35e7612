#!/usr/bin/env bash
# The watcher table of docs/performance.md ("Watchers"): the real-time paper run (10 s at the
# bridge's default period) through `perimeter router` with no watcher, one passive watcher on
# perimeter/default/**, one hung (SIGSTOPped) watcher, five watchers (two reading, one slow,
# two passive), and none again; one line each: missed / crossings, unexpected misses, the
# sample-to-all-commands p50 / p99, the least min h.
#
#   benches/watchers/table.sh [PERIMETER_BINARY]     (default: target/release/perimeter)
#
# Needs python3 with eclipse-zenoh 1.10.2 (tests/fixtures/watcher.py). Give it another build's
# binary to compare two versions on the same machine in the same minutes.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${1:-$root/target/release/perimeter}
[ -x "$bin" ] || { echo "no perimeter binary at $bin (cargo build --release)" >&2; exit 1; }
python3 -c 'import zenoh' 2>/dev/null || { echo "python3 cannot import zenoh (pip install eclipse-zenoh==1.10.2)" >&2; exit 1; }
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
endpoint=tcp/127.0.0.1:$port
logs=$(mktemp -d)
flags=(--connect "$endpoint" --no-multicast-scouting)
cleanup() { jobs -p | xargs -r kill -9 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$logs"; }
trap cleanup EXIT

"$bin" router --listen "$endpoint" --no-multicast-scouting 2>"$logs/router.log" &
for _ in $(seq 100); do (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null && break; sleep 0.1; done
"$bin" coordinator "$root/scenarios/paper.toml" "${flags[@]}" 2>"$logs/coordinator.log" &
while read -r id v s; do
  "$bin" agent --id "$id" --max-speed "$v" --guard "$s" "${flags[@]}" 2>"$logs/$id.log" &
done <<'FLEET'
d1 8.5 0.5
d2 7 0.5
d3 7 0.5
d4 5.5 0.5
d5 5.5 0.5
d6 5.5 0.5
d7 5.5 1.5
d8 5.5 1.0
d9 5.5 0.5
FLEET

row() {
  "$bin" sim "$root/scenarios/paper.toml" --duration 10 --json "${flags[@]}" 2>>"$logs/sim.log" | python3 -c '
import json, sys
r = json.load(sys.stdin)
l = r["bridge"]["command_latency"] or {}
least = min(d["min_h"] for d in r["defenders"])
print("| %-27s | %s / %s | %s | %.1f ms / %.1f ms | %.4f |" % (sys.argv[1], r["missed"], r["crossings"],
      r["missed_unexpected"], l.get("p50", 0) * 1e3, l.get("p99", 0) * 1e3, least))' "$1"
}
# Starts a watcher in mode $1 and waits until it says its subscriber is declared; $! is its pid.
watcher() {
  local out="$logs/watcher-$1-$RANDOM"
  python3 "$root/tests/fixtures/watcher.py" --connect "$endpoint" --key 'perimeter/default/**' --mode "$1" >"$out" &
  for _ in $(seq 300); do grep -q ready "$out" 2>/dev/null && return; sleep 0.1; done
  echo "a $1 watcher did not start" >&2; exit 1
}

echo "| run | missed / crossings | unexpected | sample -> all commands p50 / p99 | least min h |"
echo "|---|---|---|---|---|"
row "no watcher"
watcher passive; pid=$!
row "one passive watcher"; kill -9 "$pid"
watcher count; pid=$!; kill -STOP "$pid"
row "one hung watcher (SIGSTOP)"; kill -9 "$pid"
pids=()
for mode in count count slow passive passive; do watcher "$mode"; pids+=($!); done
row "five watchers"; kill -9 "${pids[@]}"
row "no watcher (again)"

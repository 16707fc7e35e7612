#!/usr/bin/env bash
# What the secured transport costs: the paper fleet (router, coordinator, nine agents, sim bridge,
# all on this machine) through `perimeter router` over plain tcp/, and secured (dev PKI, login,
# access control) over quic/ and tls/. Prints, per transport and run, the lockstep rate (ticks
# per second, unpaced) and the real-time bridge's sample-to-all-commands latency (p50, p99, max).
#
# Usage: deploy/compare-transports.sh [RUNS] (default 3), from a checkout with
# target/release/perimeter built (cargo build --release). Takes about 40 s per run.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/target/release/perimeter"
scenario="$root/scenarios/paper.toml"
runs="${1:-3}"
[ -x "$bin" ] || { echo "compare-transports.sh: build first: cargo build --release" >&2; exit 1; }
work="$(mktemp -d)"
pids=()
cleanup() { kill "${pids[@]}" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT

bash "$root/deploy/certs/make-dev-certs.sh" -o "$work/certs" >/dev/null 2>&1
bash "$root/deploy/zenoh/make-router-config.sh" --certs "$work/certs" -o "$work/router.json5"
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# client_flags PROTO ENDPOINT USER: how USER reaches the router.
client_flags() {
  if [ "$1" = tcp ]; then echo "-e $2 --no-multicast-scouting"; else echo "-c $work/clients-$1/client-$3.json5"; fi
}

# one_run PROTO BRIDGE-FLAGS...: starts a fleet, runs the bridge, prints its report's figures.
one_run() {
  local proto="$1" port endpoint
  shift
  port="$(free_port)"
  endpoint="$proto/127.0.0.1:$port"
  if [ "$proto" = tcp ]; then
    "$bin" router --listen "$endpoint" --no-multicast-scouting >"$work/router.log" 2>&1 &
  else
    bash "$root/deploy/zenoh/make-client-configs.sh" --certs "$work/certs" --out "$work/clients-$proto" \
      --connect "$endpoint" --path-prefix "$work/certs" >/dev/null
    "$bin" router -c "$work/router.json5" --listen "$endpoint" >"$work/router.log" 2>&1 &
  fi
  pids=($!)
  until grep -q "up, listening" "$work/router.log"; do sleep 0.1; done
  # shellcheck disable=SC2046 # the flags are words
  "$bin" coordinator "$scenario" $(client_flags "$proto" "$endpoint" coordinator) >"$work/coordinator.log" 2>&1 &
  pids+=($!)
  while read -r id speed guard; do
    # shellcheck disable=SC2046
    "$bin" agent --id "$id" --max-speed "$speed" --guard "$guard" \
      $(client_flags "$proto" "$endpoint" "$id") >"$work/agent-$id.log" 2>&1 &
    pids+=($!)
  done < <(python3 -c 'import sys, tomllib
for d in tomllib.load(open(sys.argv[1], "rb"))["defender"]: print(d["id"], d["max_speed"], d["guard"])' "$scenario")
  # shellcheck disable=SC2046
  "$bin" sim "$scenario" "$@" --dt 0.001 --duration 4 --json $(client_flags "$proto" "$endpoint" sim) >"$work/report.json"
  kill "${pids[@]}" 2>/dev/null || true
  wait 2>/dev/null || true
  python3 -c 'import json, sys
r = json.load(open(sys.argv[1])); b = r["bridge"]; l = b.get("command_latency")
if b["mode"] == "lockstep": print("%-5s lockstep  %4.0f ticks/s" % (sys.argv[2], 4000 / b["wall_time"]))
else: print("%-5s real time sample -> all commands p50 %.2f ms, p99 %.2f ms, max %.2f ms" % (sys.argv[2], 1e3 * l["p50"], 1e3 * l["p99"], 1e3 * l["max"]))' \
    "$work/report.json" "$proto"
}

for run in $(seq "$runs"); do
  echo "run $run"
  for proto in tcp quic tls; do one_run "$proto" --lockstep; done
  for proto in tcp quic tls; do one_run "$proto"; done
done

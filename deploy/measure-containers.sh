#!/usr/bin/env bash
# What containers cost: the secured paper fleet (router, coordinator, nine agents, the sim bridge;
# QUIC, login, access control) as local processes and as containers (deploy/compose-up.sh), one
# after the other in each run, on this machine. Prints, per run and kind: the time from start
# (`compose up`, or starting the processes) to every lease acknowledged, and the real-time
# bridge's sample-to-all-commands latency (p50, p99, max) over a 10 s run of scenarios/paper.toml.
#
# Usage: deploy/measure-containers.sh [RUNS] (default 3), from a checkout; builds the release
# binary and a throw-away image (removed at the end). Takes about a minute per run.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/target/release/perimeter"
scenario="$root/scenarios/paper.toml"
runs="${1:-3}"
[[ "$runs" =~ ^[1-9][0-9]*$ ]] || { echo "measure-containers.sh: RUNS must be a positive number, got '$runs'" >&2; exit 1; }
command -v python3 >/dev/null || { echo "measure-containers.sh: python3 is not installed" >&2; exit 1; }
(cd "$root" && cargo build --release --bin perimeter)

work="$(mktemp -d)"
image="perimeter-measure:$$"
project="pmeasure$$"
pids=()
cleanup() {
  kill "${pids[@]}" 2>/dev/null || true
  wait 2>/dev/null || true
  [ -f "$work/containers/compose.fleet.yaml" ] &&
    bash "$root/deploy/compose-up.sh" --down --project "$project" --secrets "$work/containers" >/dev/null 2>&1
  docker rmi --force "$image" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
bash "$root/deploy/build-image.sh" --binary "$bin" --tag "$image"

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
# leased_count: defenders alive with an acknowledged lease, from `perimeter status --json` on stdin.
leased_count() {
  python3 -c 'import json, sys
try: s = json.loads(sys.stdin.read())
except ValueError: print(0); sys.exit()
print(sum(1 for d in s["defenders"] if d["alive"] and d["acknowledged"] and d["lease"] is not None))'
}
latency() {
  python3 -c 'import json, sys
r = json.load(open(sys.argv[1])); b = r["bridge"]; l = b["command_latency"]
print("p50 %5.2f ms  p99 %6.2f ms  max %6.2f ms  (%d samples, missed %d)" % (1e3 * l["p50"], 1e3 * l["p99"], 1e3 * l["max"], l["samples"], r["missed"]))' "$1"
}
now() { date +%s.%N; }
elapsed() { python3 -c 'import sys; print("%.1f" % (float(sys.argv[2]) - float(sys.argv[1])))' "$1" "$2"; }

# The local fleet's PKI and configuration, as the secured tests make them.
bash "$root/deploy/certs/make-dev-certs.sh" -o "$work/local" >/dev/null
bash "$root/deploy/zenoh/make-router-config.sh" --certs "$work/local" -o "$work/local/router.json5"

local_run() {
  local port endpoint started t
  port="$(free_port)"
  endpoint="quic/127.0.0.1:$port"
  bash "$root/deploy/zenoh/make-client-configs.sh" --certs "$work/local" --out "$work/local/zenoh" \
    --connect "$endpoint" --path-prefix "$work/local" >/dev/null
  started="$(now)"
  "$bin" router -c "$work/local/router.json5" --listen "$endpoint" --listen "tls/127.0.0.1:$port" \
    >"$work/router.log" 2>&1 &
  pids=($!)
  until grep -qs "up, listening" "$work/router.log"; do sleep 0.05; done
  "$bin" coordinator "$scenario" -c "$work/local/zenoh/client-coordinator.json5" >"$work/coordinator.log" 2>&1 &
  pids+=($!)
  while read -r id speed guard; do
    "$bin" agent --id "$id" --max-speed "$speed" --guard "$guard" -c "$work/local/zenoh/client-$id.json5" \
      >"$work/agent-$id.log" 2>&1 &
    pids+=($!)
  done < <(python3 -c 'import sys, tomllib
for d in tomllib.load(open(sys.argv[1], "rb"))["defender"]: print(d["id"], d["max_speed"], d["guard"])' "$scenario")
  until [ "$("$bin" status --json --timeout 1 -c "$work/local/zenoh/client-observer.json5" 2>/dev/null | leased_count)" -ge 9 ]; do
    sleep 0.05
  done
  t="$(elapsed "$started" "$(now)")"
  "$bin" sim "$scenario" --json -c "$work/local/zenoh/client-sim.json5" 2>/dev/null >"$work/local.json"
  kill "${pids[@]}" 2>/dev/null || true
  wait 2>/dev/null || true
  pids=()
  printf 'processes   start -> all leases %5s s   real time %s\n' "$t" "$(latency "$work/local.json")"
}

container_run() {
  local t
  rm -rf "$work/containers"
  # compose-up.sh times `compose up` to every lease acknowledged itself.
  t="$(bash "$root/deploy/compose-up.sh" --project "$project" --secrets "$work/containers" --image "$image" \
    --bind 127.0.0.1 --port "$(free_port)" --env-file "$work/env" |
    awk '/^every lease acknowledged/ {print $4}')"
  if docker compose version >/dev/null 2>&1; then tool=(docker compose); else tool=(docker-compose); fi
  "${tool[@]}" --env-file "$work/env" -p "$project" -f "$root/deploy/compose.yaml" \
    -f "$work/containers/compose.fleet.yaml" run --rm -T sim --json 2>/dev/null >"$work/containers.json"
  bash "$root/deploy/compose-up.sh" --down --project "$project" --secrets "$work/containers" >/dev/null 2>&1
  printf 'containers  start -> all leases %5s s   real time %s\n' "$t" "$(latency "$work/containers.json")"
}

for run in $(seq "$runs"); do
  echo "run $run"
  local_run
  container_run
done

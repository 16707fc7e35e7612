#!/usr/bin/env bash
# The robot-dynamics table of docs/performance.md ("Robots of limited acceleration"): the
# Python world of examples/python/world.py (stock eclipse-zenoh, JSON, 100 Hz, drivers that
# publish nothing but poses) against a fleet of agent processes, `perimeter router` and the
# coordinator, 10 s of the paper's intruder per row, one fresh fleet per row. Each row: the
# world's own judgement of every crossing and of whether an alarm of the defender's agent
# announced each miss.
#
#   benches/dynamics/table.sh [PERIMETER_BINARY]     (default: target/release/perimeter)
#
# Rows: the paper's plan (no [control] budget) on robots of instant velocity, 40 and 15 m/s^2
# and with a tracker error of 5 cm; Table I's nine twice, planner-placed, without and with a
# 10 ms / 20 ms [control] budget, on robots of 40 and 15 m/s^2 the plan does not know; and
# scenarios/accel-40.toml with that budget and accel-15.toml with a 5 ms / 12.5 ms one (its
# fleet holds no 10 ms period; its world then runs at 200 Hz), the limit declared, on robots of
# exactly that limit; and accel-40 once more with a 5 cm tracker error, declared as a 15 cm
# position_error.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${1:-$root/target/release/perimeter}
[ -x "$bin" ] || { echo "no perimeter binary at $bin (cargo build --release)" >&2; exit 1; }
python3 -c 'import zenoh' 2>/dev/null || { echo "python3 cannot import zenoh (pip install eclipse-zenoh==1.10.2)" >&2; exit 1; }
work=$(mktemp -d)
cleanup() { jobs -p | xargs -r kill -9 2>/dev/null || true; wait 2>/dev/null || true; [ -n "${KEEP_LOGS:-}" ] || rm -rf "$work"; }
trap cleanup EXIT

# The scenarios the rows need beyond the project's own, written into $work.
python3 - "$root" "$work" <<'PY'
import sys
root, work = sys.argv[1], sys.argv[2]
budget = "[control]\nperiod = 0.01\nlatency_budget = 0.02\n\n[sim]"
text = open(f"{root}/scenarios/paper-auto.toml").read()
head, sim = text[: text.index("[sim]")], text[text.index("[sim]") :]
again = head[head.index("[[defender]]") :].replace('id = "d', 'id = "e')
open(f"{work}/doubled.toml", "w").write(head + again + sim)
open(f"{work}/doubled-budget.toml", "w").write(head + again + sim.replace("[sim]", budget, 1))
fast = "[control]\nperiod = 0.005\nlatency_budget = 0.0125\n\n[sim]"
for a, control in (("40", budget), ("15", fast)):
    accel = open(f"{root}/scenarios/accel-{a}.toml").read()
    open(f"{work}/accel-{a}.toml", "w").write(accel.replace("[sim]", control, 1))
tracked = open(f"{work}/accel-40.toml").read().replace("epsilon = 0.001", "epsilon = 0.001\nposition_error = 0.15", 1)
open(f"{work}/accel-40-tracked.toml", "w").write(tracked)
PY

# row LABEL SCENARIO WORLD_FLAGS...: a fleet for SCENARIO (each agent told its dynamics), the
# world for 10 s, one table line.
row() {
  local label=$1 scenario=$2
  shift 2
  local port endpoint
  port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  endpoint=tcp/127.0.0.1:$port
  local flags=(--connect "$endpoint" --no-multicast-scouting)
  local pids=()
  "$bin" router --listen "$endpoint" --no-multicast-scouting >"$work/router.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 100); do (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null && break; sleep 0.1; done
  "$bin" coordinator "$scenario" "${flags[@]}" 2>"$work/coordinator.log" &
  pids+=($!)
  while read -r -a agent; do
    "$bin" agent "${agent[@]}" --command-encoding json "${flags[@]}" 2>>"$work/agents.log" &
    pids+=($!)
  done < <(python3 - "$scenario" <<'PY'
import sys, tomllib
s = tomllib.load(open(sys.argv[1], "rb"))
error = s["intruder"].get("position_error", 0)
for d in s["defender"]:
    flags = ["--id", d["id"], "--max-speed", str(d["max_speed"]), "--guard", str(d["guard"])]
    if "max_accel" in d:
        flags += ["--max-accel", str(d["max_accel"])]
    if error:
        flags += ["--position-error", str(error)]
    print(" ".join(flags))
PY
)
  # Exit 3 (infeasible) still prints the plan the coordinator runs.
  "$bin" plan "$scenario" --json >"$work/plan.json" || [ $? -eq 3 ] || { echo "| $label | the scenario does not plan |"; return; }
  python3 "$root/examples/python/world.py" --connect "$endpoint" --scenario "$scenario" \
    --plan "$work/plan.json" --duration 10 "$@" 2>>"$work/world.log" | tail -n 1 | python3 -c '
import json, sys
f = json.loads(sys.stdin.read())
raised = ", ".join(f"{k} {v}" for k, v in f["alarms_raised"].items()) or "none"
print("| %s | %d | %d | %d | %s | %d | %s |" % (sys.argv[1], f["crossings"], f["missed"],
      f["missed_unannounced"], raised, f["degraded_commands"], f["least_h"]))' "$label"
  kill "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
}

echo "| robots, plan | crossings | missed | missed with no alarm | alarms raised (times) | degraded commands | least h the agents reported |"
echo "|---|---|---|---|---|---|---|"
paper=$root/scenarios/paper.toml
row "instant, the paper's plan" "$paper"
row "40 m/s², the paper's plan" "$paper" --accel 40
row "15 m/s², the paper's plan" "$paper" --accel 15
row "instant, tracker σ = 5 cm, the paper's plan" "$paper" --tracker-error 0.05
row "40 m/s², 18 robots" "$work/doubled.toml" --accel 40
row "15 m/s², 18 robots" "$work/doubled.toml" --accel 15
row "40 m/s², 18 robots, 10/20 ms budget" "$work/doubled-budget.toml" --accel 40
row "15 m/s², 18 robots, 10/20 ms budget" "$work/doubled-budget.toml" --accel 15
row "40 m/s² declared: accel-40, 10/20 ms budget" "$work/accel-40.toml" --accel 40
row "15 m/s² declared: accel-15, 5/12.5 ms budget, 200 Hz" "$work/accel-15.toml" --accel 15 --dt 0.005
row "40 m/s² declared, tracker σ = 5 cm (position_error 15 cm)" "$work/accel-40-tracked.toml" --accel 40 --tracker-error 0.05

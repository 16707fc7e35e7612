#!/usr/bin/env bash
# The secured fleet of a scenario in containers, in one command: makes the development PKI and
# the Zenoh configurations when they are missing (certs/make-dev-certs.sh, zenoh/make-*.sh),
# builds the image when it is missing (build-image.sh), writes one compose service per defender
# of the scenario, each with its own parameters (max_speed, guard) and its own login, into an
# override file, brings up the router, the coordinator and the agents, and waits until every
# defender holds an acknowledged lease. Then, from the repository root:
#
#   docker compose -f deploy/compose.yaml run --rm sim --json      # a real-time run, its report
#   docker compose -f deploy/compose.yaml run --rm status --json   # roster, leases, alarms
#
# Usage: deploy/compose-up.sh [--scenario FILE] [--secrets DIR] [--project NAME] [--image TAG]
#                             [--port N] [--bind ADDR] [--site NAME] [--routers N]
#                             [--failover IDS] [--spare ID:MAX_SPEED:GUARD]...
#                             [--env-file FILE] [--timeout S] [--down]
#   --scenario FILE  the fleet: every [[defender]] of it gets its own agent service (default
#                    scenarios/paper.toml, the paper's nine robots); the coordinator and the sim
#                    bridge run the same file
#   --secrets DIR    PKI, credentials, configurations, the override (default deploy/secrets)
#   --project NAME   the compose project (default perimeter)
#   --image TAG      default perimeter:dev
#   --port N, --bind ADDR   where the router is published on the host (default 0.0.0.0:7447)
#   --routers N      1 (default), or a mesh of N routers (at most 9): perimeter-router,
#                    perimeter-router-2, ..., each connected to every one before it; the k-th
#                    defender (from 0, in file order) connects to router k mod N + 1, the
#                    coordinator to the first
#   --failover IDS   these defenders (space-separated, or "all") are given every router, their
#                    own first, and fail over to the next when theirs goes
#   --spare SPEC     a spare agent ID:MAX_SPEED:GUARD, with its own login, not started:
#                    `docker compose ... up -d ID` adds it to the fleet later; repeatable
#   --env-file FILE  where the settings go for later compose commands (default deploy/.env,
#                    which compose reads by itself; a .env that this script did not write is
#                    never overwritten)
#   --timeout S      how long to wait for the fleet (default 180)
#   --down           stop and remove the project's containers, network and volumes instead
#                    (with the same --project and --secrets as it was brought up with)
#
# Works with `docker compose` (v2) or `docker-compose` (1.29, Debian 12's); needs python3 (3.11,
# for tomllib) and openssl.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
scenario="$root/scenarios/paper.toml"
secrets="$here/secrets"
project="perimeter"
image="perimeter:dev"
port=7447
bind="0.0.0.0"
site="default"
routers=1
failover=""
spares=()
env_file="$here/.env"
timeout=180
down=false

die() { echo "compose-up.sh: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="${2:?--scenario needs a file}"; shift 2 ;;
    --secrets) secrets="${2:?--secrets needs a directory}"; shift 2 ;;
    --project) project="${2:?--project needs a name}"; shift 2 ;;
    --image) image="${2:?--image needs a tag}"; shift 2 ;;
    --port) port="${2:?--port needs a number}"; shift 2 ;;
    --bind) bind="${2:?--bind needs an address}"; shift 2 ;;
    --site) site="${2:?--site needs a name}"; shift 2 ;;
    --routers) routers="${2:?--routers needs a number}"; shift 2 ;;
    --failover) failover="${2?--failover needs a list}"; shift 2 ;;
    --spare) spares+=("${2:?--spare needs ID:MAX_SPEED:GUARD}"); shift 2 ;;
    --env-file) env_file="${2:?--env-file needs a file}"; shift 2 ;;
    --timeout) timeout="${2:?--timeout needs seconds}"; shift 2 ;;
    --down) down=true; shift ;;
    -h|--help) sed -n '2,/^set -e/{/^set -e/!p}' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

[[ "$project" =~ ^[a-z0-9][a-z0-9_-]*$ ]] || die "--project '$project': lower-case letters, digits, '_' and '-'"
[[ "$routers" =~ ^[1-9]$ ]] || die "--routers must be 1 to 9, got '$routers'"
if ! [[ "$port" =~ ^[0-9]+$ ]] || [ "$port" -lt 1 ] || [ "$port" -gt 65535 ]; then
  die "--port must be a port number, got '$port'"
fi
[[ "$timeout" =~ ^[0-9]+$ ]] || die "--timeout must be a whole number of seconds, got '$timeout'"
[[ "$site" =~ ^[A-Za-z0-9_-]{1,64}$ ]] || die "--site '$site' is not a valid name"
command -v docker >/dev/null || die "docker is not installed"
docker info >/dev/null 2>&1 || die "cannot reach the Docker daemon (is it running, and may this user use it?)"
if docker compose version >/dev/null 2>&1; then
  compose_tool=(docker compose)
elif command -v docker-compose >/dev/null; then
  compose_tool=(docker-compose)
else
  die "neither 'docker compose' nor 'docker-compose' is installed"
fi

mkdir -p "$secrets"
secrets="$(cd "$secrets" && pwd)"
override="$secrets/compose.fleet.yaml"
# Everything compose needs to know, also for the commands run after this script (via the env file).
export COMPOSE_PROJECT_NAME="$project" PERIMETER_IMAGE="$image" PERIMETER_SECRETS="$secrets" \
  PERIMETER_PORT="$port" PERIMETER_BIND="$bind" PERIMETER_SITE="$site"
compose() { "${compose_tool[@]}" --project-name "$project" -f "$here/compose.yaml" -f "$override" "$@"; }

if [ "$down" = true ]; then
  [ -f "$override" ] || die "$override is missing: nothing was brought up with --secrets $secrets"
  # Every service, the spares' and the tools' too, so that none of their containers is left.
  # deploy/.env sets COMPOSE_IGNORE_ORPHANS for the commands given compose.yaml alone, and
  # docker-compose 1.29 refuses it together with --remove-orphans; in both tools the environment
  # overrides the .env file.
  export COMPOSE_IGNORE_ORPHANS=false
  compose --profile spares --profile tools down --remove-orphans --volumes --timeout 5
  exit 0
fi

command -v python3 >/dev/null || die "python3 is not installed (it reads the scenario file)"
command -v openssl >/dev/null || die "openssl is not installed (it makes the PKI)"
[ -r "$scenario" ] || die "cannot read the scenario $scenario"
scenario="$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")"
export PERIMETER_SCENARIO="$scenario"

# The defenders of the scenario and the spares: "id max_speed guard kind max_accel
# position_error" per line (max_accel "-" for a robot of instant velocity; position_error the
# scenario's [intruder] one, every agent's tracker accuracy).
fleet="$(python3 - "$scenario" "${spares[@]+"${spares[@]}"}" <<'EOF'
import re, sys, tomllib
path, spares = sys.argv[1], sys.argv[2:]
try:
    with open(path, "rb") as f:
        scenario = tomllib.load(f)
except (OSError, tomllib.TOMLDecodeError) as e:
    sys.exit(f"compose-up.sh: {path}: {e}")
defenders = scenario.get("defender", [])
position_error = scenario.get("intruder", {}).get("position_error", 0)
if not defenders:
    sys.exit(f"compose-up.sh: {path} lists no [[defender]]: for a fleet not known in advance use "
             "`docker compose up -d --scale agent=N` (docs/deploy.md)")
rows = []
for d in defenders:
    missing = [k for k in ("id", "max_speed", "guard") if k not in d]
    if missing:
        sys.exit(f"compose-up.sh: {path}: a [[defender]] lacks {', '.join(missing)}")
    accel = d.get("max_accel")
    rows.append((str(d["id"]), float(d["max_speed"]), float(d["guard"]), "defender",
                 "-" if accel is None else repr(float(accel))))
for s in spares:
    parts = s.split(":")
    try:
        rows.append((parts[0], float(parts[1]), float(parts[2]), "spare", "-"))
    except (IndexError, ValueError):
        sys.exit(f"compose-up.sh: --spare {s!r}: expected ID:MAX_SPEED:GUARD, e.g. d10:5.5:0.5")
seen = set()
for id_, v, g, *_ in rows:
    if not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", id_) or id_ in seen:
        sys.exit(f"compose-up.sh: defender id {id_!r} is not a valid, unique name")
    if not (v > 0 and g > 0):
        sys.exit(f"compose-up.sh: {id_}: max_speed and guard must be positive")
    seen.add(id_)
for id_, v, g, kind, accel in rows:
    print(id_, repr(v), repr(g), kind, accel, repr(float(position_error)))
EOF
)"
ids="$(awk '{print $1}' <<<"$fleet" | tr '\n' ' ')"
router_names=(perimeter-router)
for k in $(seq 2 "$routers"); do router_names+=("perimeter-router-$k"); done

# The PKI and credentials, when a file, a user or a router's name is missing.
needs_pki=false
for f in ca.pem router.pem router.key credentials.txt; do [ -f "$secrets/$f" ] || needs_pki=true; done
users="coordinator sim observer $ids"
[ "$routers" -gt 1 ] && users="$users router"
if [ "$needs_pki" = false ]; then
  for u in $users; do grep -q "^$u:" "$secrets/credentials.txt" || needs_pki=true; done
  sans="$(openssl x509 -in "$secrets/router.pem" -noout -ext subjectAltName 2>/dev/null || true)"
  for name in "${router_names[@]}"; do grep -Eq "DNS:$name(,|$)" <<<"$sans" || needs_pki=true; done
fi
if [ "$needs_pki" = true ]; then
  cert_args=(-o "$secrets" --agents "$ids")
  [ "$routers" -gt 1 ] && cert_args+=(--mesh)
  for name in "${router_names[@]:1}"; do cert_args+=(--host "$name"); done
  bash "$here/certs/make-dev-certs.sh" "${cert_args[@]}"
fi

# The routers' and clients' configurations, when missing or older than the credentials.
stale() { [ ! -f "$1" ] || [ "$secrets/credentials.txt" -nt "$1" ]; }
for k in $(seq 1 "$routers"); do
  file="$secrets/router.json5"
  [ "$k" -gt 1 ] && file="$secrets/router-$k.json5"
  stale "$file" || continue
  peers=()
  for j in $(seq 1 $((k - 1))); do peers+=(--connect "quic/${router_names[$((j - 1))]}:7447"); done
  bash "$here/zenoh/make-router-config.sh" --certs "$secrets" --path-prefix /etc/perimeter/certs \
    --site "$site" "${peers[@]+"${peers[@]}"}" -o "$file"
done
if stale "$secrets/zenoh/client-observer.json5"; then
  bash "$here/zenoh/make-client-configs.sh" --certs "$secrets" --out "$secrets/zenoh" >/dev/null
fi

# The containers run as the image's user 10001, who must read the secrets: as root, hand them
# over; otherwise run the containers as the user who owns them.
if [ "$(id -u)" = 0 ]; then
  chown -R 10001:10001 "$secrets"
  export PERIMETER_USER="10001:10001"
else
  PERIMETER_USER="$(id -u):$(id -g)"
  export PERIMETER_USER
fi

# The override: the mesh's other routers, and one agent service per defender and spare.
FLEET="$fleet" python3 - "$routers" "$failover" >"$override.tmp" <<'EOF'
import os, sys
routers, failover = int(sys.argv[1]), sys.argv[2].split()
fleet = [line.split() for line in os.environ["FLEET"].splitlines() if line.strip()]
name = lambda k: "perimeter-router" if k == 1 else f"perimeter-router-{k}"
service = lambda k: "router" if k == 1 else f"router-{k}"
out = ["# Generated by deploy/compose-up.sh: the routers of the mesh beyond the first, and one agent",
       "# per defender, each with its own parameters and its own login (client-ID.json5). Do not edit:",
       "# run compose-up.sh again.",
       "x-base: &base",
       "  image: ${PERIMETER_IMAGE:-perimeter:dev}",
       "  user: ${PERIMETER_USER:-10001:10001}",
       "  restart: unless-stopped",
       "  read_only: true",
       "  cap_drop: [ALL]",
       '  security_opt: ["no-new-privileges:true"]',
       "",
       "services:"]
for k in range(2, routers + 1):
    out += [f"  {service(k)}:",
            "    <<: *base",
            f'    command: ["router", "-c", "/etc/perimeter/certs/router-{k}.json5"]',
            "    environment:",
            "      RUST_LOG: ${RUST_LOG:-info,zenoh_link_tls=error}",
            "    healthcheck:",
            '      test: ["CMD", "/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/7447"]',
            "      interval: 2s",
            "      timeout: 2s",
            "      start_period: 20s",
            "      retries: 3",
            "    volumes:",
            "      - ${PERIMETER_SECRETS:-./secrets}:/etc/perimeter/certs:ro",
            "    networks:",
            "      default:",
            f"        aliases: [{name(k)}]"]
for index, (id_, speed, guard, kind, accel, position_error) in enumerate(fleet):
    home = index % routers + 1
    order = [home] + [k for k in range(1, routers + 1) if k != home]
    if not ("all" in failover or id_ in failover):
        order = order[:1]
    connect = "".join(f', "-e", "quic/{name(k)}:7447"' for k in order) if routers > 1 else ""
    out += [f"  {id_}:",
            "    <<: *base",
            f"    hostname: {id_}"]
    if kind == "spare":
        out += ["    profiles: [spares]"]
    out += ["    depends_on:",
            f"      {service(home)}:",
            "        condition: service_healthy",
            f'    command: ["agent", "-c", "/etc/perimeter/zenoh/client.json5", "--site", "${{PERIMETER_SITE:-default}}"{connect}]',
            "    environment:",
            "      RUST_LOG: ${RUST_LOG:-info}",
            f"      PERIMETER_HEALTH_HOST: {name(home)}",
            f'      PERIMETER_AGENT_ID: "{id_}"',
            f'      PERIMETER_MAX_SPEED: "{speed}"',
            f'      PERIMETER_GUARD: "{guard}"']
    if accel != "-":
        out += [f'      PERIMETER_MAX_ACCEL: "{accel}"']
    if float(position_error) > 0:
        out += [f'      PERIMETER_POSITION_ERROR: "{position_error}"']
    out += ["    volumes:",
            "      - ${PERIMETER_SECRETS:-./secrets}/ca.pem:/etc/perimeter/certs/ca.pem:ro",
            f"      - ${{PERIMETER_SECRETS:-./secrets}}/zenoh/client-{id_}.json5:/etc/perimeter/zenoh/client.json5:ro",
            "    # SIGTERM: the agent announces that it leaves and the coordinator re-plans at once.",
            "    stop_grace_period: 5s"]
print("\n".join(out))
EOF
mv "$override.tmp" "$override"

# The settings, for the compose commands that follow (compose reads deploy/.env by itself).
if [ -f "$env_file" ] && ! head -n 1 "$env_file" | grep -q '^# Written by deploy/compose-up.sh'; then
  die "$env_file exists and was not written by this script: move it away, or give --env-file"
fi
{
  echo "# Written by deploy/compose-up.sh; compose reads it. Run compose-up.sh again to change it."
  for v in COMPOSE_PROJECT_NAME PERIMETER_IMAGE PERIMETER_SECRETS PERIMETER_SCENARIO PERIMETER_PORT \
    PERIMETER_BIND PERIMETER_SITE PERIMETER_USER; do
    echo "$v=${!v}"
  done
  # The per-defender services live in the override: commands given compose.yaml alone are
  # not to call them orphans.
  echo "COMPOSE_IGNORE_ORPHANS=true"
} >"$env_file"

if ! docker image inspect "$image" >/dev/null 2>&1; then
  bash "$here/build-image.sh" --tag "$image"
fi

services=(router coordinator)
for k in $(seq 2 "$routers"); do services+=("router-$k"); done
while read -r id _ _ kind _; do [ "$kind" = spare ] || services+=("$id"); done <<<"$fleet"
defenders=$(grep -c ' defender ' <<<"$fleet")

started=$(date +%s.%N)
compose up -d --no-build "${services[@]}"

# Waits until the coordinator reports every defender of the scenario alive with an
# acknowledged lease; asks it from inside its container, as its own health check does.
coordinator="$(compose ps -q coordinator)"
deadline=$(($(date +%s) + timeout))
while :; do
  report="$(docker exec "$coordinator" perimeter status --json --timeout 1 \
    -c /etc/perimeter/zenoh/client.json5 --site "$site" 2>/dev/null || true)"
  leased="$(python3 -c 'import json, sys
try: s = json.loads(sys.stdin.read())
except ValueError: print(0); sys.exit()
print(sum(1 for d in s["defenders"] if d["alive"] and d["acknowledged"] and d["lease"] is not None))' <<<"$report")"
  [ "$leased" -ge "$defenders" ] && break
  [ "$(date +%s)" -lt "$deadline" ] || die "after ${timeout} s, $leased of $defenders defenders hold an acknowledged lease (docker compose logs coordinator)"
  sleep 0.2
done
ready=$(date +%s.%N)
python3 -c 'import sys; print("every lease acknowledged %.1f s after compose up (%s defenders)" % (float(sys.argv[2]) - float(sys.argv[1]), sys.argv[3]))' \
  "$started" "$ready" "$defenders"

echo "containers and their addresses on the project's network:"
for c in $(compose ps -q); do
  docker inspect --format '  {{.Name}} {{range .NetworkSettings.Networks}}{{.IPAddress}} {{end}}' "$c" | sed 's|/||'
done
relative() { python3 -c 'import os, sys; print(os.path.relpath(sys.argv[1]))' "$1"; }
then_run="${compose_tool[*]} -f $(relative "$here/compose.yaml")"
[ "$env_file" = "$here/.env" ] || then_run="$then_run --env-file $env_file"
cat <<EOT
next:
  $then_run run --rm sim --json     # a real-time run of $(basename "$scenario"), its report
  $then_run run --rm status         # roster, leases, alarms
  $(relative "$here/compose-up.sh") --down$([ "$project" = perimeter ] || echo " --project $project")$([ "$secrets" = "$here/secrets" ] || echo " --secrets $secrets")       # stop and remove it all
EOT

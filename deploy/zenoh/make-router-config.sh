#!/usr/bin/env bash
# The secured router's Zenoh configuration (JSON5), for `zenohd -c` and `perimeter router -c`.
#
# QUIC (TLS 1.3) and TLS on the listening endpoints, username/password authentication against
# a dictionary file, and access control with default deny and one role per kind of process.
# Zenoh's rules have no variables, so every defender gets its own subject and rules (its user
# name is its defender id); this script writes them from the users of the credentials file,
# which is the single list of who may connect:
#
#   coordinator   may put leases, plans and alarms; hears announcements, acks, the agents' own
#                 alarms, the intruder, poses, the sim's world, drivers' lateness reports, the
#                 run clock, the agents' and coordinators' liveliness; serves plan,
#                 leases, status, forget; asks the agents' state (and its own status, for
#                 health checks)
#   sim           (the sim bridge) may put the intruder, every pose, its world, every
#                 lateness report, the run clock and report;
#                 hears commands, acks, leases, alarms and the agents' liveliness; asks the
#                 plan, leases, status and agents' state
#   tracker       may put the intruder only (a real tracker in place of the sim bridge)
#   observer      read-only: hears everything of the site, asks status, plan, leases, states;
#                 and forget (`perimeter forget`), which changes only the status's departed list
#   fleet         (optional) interchangeable agents, e.g. `docker compose --scale`: the agent
#                 role with any defender id (weaker: one fleet member can speak for another)
#   router        (optional) the other routers of a mesh: everything of the site, both ways
#                 (each router checks its own clients; routers pass on what they admitted)
#   any other     an agent whose defender id is the user name: may put only its own announce,
#   user          ack, command and alarms, declare only its own state queryable and liveliness token,
#                 and hears only its own lease, its own pose, the intruder and the sim's world
#
# Usage: make-router-config.sh --certs DIR [--path-prefix DIR] [--site NAME]
#                              [--listen ENDPOINT]... [--connect ENDPOINT]... [--mtls] [-o FILE]
#   --certs DIR        where make-dev-certs.sh wrote ca.pem, router.{pem,key}, credentials.txt
#   --path-prefix DIR  the directory those files have where the router runs (default: DIR,
#                      absolute), e.g. /etc/perimeter/certs in a container
#   --site NAME        the key prefix perimeter/NAME/ (default: default)
#   --listen ENDPOINT  quic/ or tls/ only; default both quic/0.0.0.0:7447 (UDP, what the
#                      clients use) and tls/0.0.0.0:7447 (TCP: for networks without UDP and
#                      for the health probes). Zenoh 1.10's tls/ link is unsound under
#                      two-way load (eclipse-zenoh/zenoh#2557, docs/deploy.md): give
#                      --listen quic/0.0.0.0:7447 alone to close it
#   --connect ENDPOINT another router of a mesh to connect to (quic/ or tls/), logging in
#                      as the `router` user of the credentials file (make-dev-certs.sh --mesh);
#                      repeatable. The router retries until the other one is up
#   --mtls             also require a client certificate whose CN is the user name
set -euo pipefail
set -f # key expressions contain * and **: never glob them

certs=""
prefix=""
site="default"
listens=()
connects=()
mtls=false
output="-"

die() { echo "make-router-config.sh: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --certs) certs="${2:?--certs needs a directory}"; shift 2 ;;
    --path-prefix) prefix="${2:?--path-prefix needs a directory}"; shift 2 ;;
    --site) site="${2:?--site needs a name}"; shift 2 ;;
    --listen) listens+=("${2:?--listen needs an endpoint}"); shift 2 ;;
    --connect) connects+=("${2:?--connect needs an endpoint}"); shift 2 ;;
    --mtls) mtls=true; shift ;;
    -o|--output) output="${2:?-o needs a file}"; shift 2 ;;
    -h|--help) sed -n '2,/^set -e/{/^set -e/!p}' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

[ -n "$certs" ] || die "--certs DIR is required (the output of make-dev-certs.sh)"
credentials="$certs/credentials.txt"
[ -r "$credentials" ] || die "cannot read $credentials"
[[ "$site" =~ ^[A-Za-z0-9_-]{1,64}$ ]] || die "--site '$site' is not a valid name (letters, digits, '_' and '-')"
[ -n "$prefix" ] || prefix="$(cd "$certs" && pwd)"
[ ${#listens[@]} -gt 0 ] || listens=("quic/0.0.0.0:7447" "tls/0.0.0.0:7447")

# The subjects match on the link protocols the router listens on: only encrypted ones.
protocols=""
for l in "${listens[@]}"; do
  protocol="${l%%/*}"
  case "$protocol" in
    quic|tls) case "$protocols" in *"\"$protocol\""*) ;; *) protocols="$protocols\"$protocol\", " ;; esac ;;
    *) die "--listen '$l': only quic/ and tls/ endpoints carry the certificates and login" ;;
  esac
done
protocols="${protocols%, }"

roles=" coordinator sim tracker observer fleet router "
users=()
router_password=""
while IFS= read -r line || [ -n "$line" ]; do
  [ -n "$line" ] || continue
  user="${line%%:*}"
  [[ "$user" =~ ^[A-Za-z0-9_-]{1,64}$ ]] || die "$credentials: user '$user' is not a valid name"
  users+=("$user")
  [ "$user" != router ] || router_password="${line#*:}"
done <"$credentials"
[ ${#users[@]} -gt 0 ] || die "$credentials lists no user"
for c in "${connects[@]+"${connects[@]}"}"; do
  case "$c" in
    quic/* | tls/*) ;;
    *) die "--connect '$c': only quic/ and tls/ endpoints carry the certificates and login" ;;
  esac
done
if [ ${#connects[@]} -gt 0 ]; then
  [ -n "$router_password" ] || die "--connect needs the 'router' user in $credentials (make-dev-certs.sh --mesh)"
  [[ "$router_password" =~ ^[A-Za-z0-9_.-]+$ ]] || die "$credentials: the router's password has characters this script does not quote"
fi

P="perimeter/$site"
rules=""
subjects=""
policies=""

# rule ID FLOW "MESSAGE..." "KEY..." : one allow rule, keys relative to perimeter/SITE/.
rule() {
  local id="$1" flow="$2" messages="" keys="" m k
  for m in $3; do messages="$messages\"$m\", "; done
  for k in $4; do keys="$keys\"$P/$k\", "; done
  rules="$rules      { id: \"$id\", permission: \"allow\", flows: [\"$flow\"], messages: [${messages%, }], key_exprs: [${keys%, }] },
"
}

# role USER RULE-ID... : the subject (the authenticated user, over QUIC or TLS) and its policy.
role() {
  local user="$1" ids="" id
  shift
  for id in "$@"; do ids="$ids\"$id\", "; done
  local cn=""
  [ "$mtls" = true ] && cn=" cert_common_names: [\"$user\"],"
  subjects="$subjects      { id: \"$user\", usernames: [\"$user\"],$cn link_protocols: [$protocols] },
"
  policies="$policies      { id: \"$user\", subjects: [\"$user\"], rules: [${ids%, }] },
"
}

# publishes USER "KEY..." ["SUBSCRIBED..."] : rules USER-put and USER-listened. USER may put on
# the keys, and is told of the subscribers to them: a declared publisher sends only while it
# knows of a subscriber (Zenoh's write-side filtering), so the egress "declare_subscriber" rule
# must include the subscribers' own key expressions, SUBSCRIBED when they are wildcards wider
# than the keys (the bridge listens to every agent's command at once, on agent/*/command).
# Knowing that someone listens gives away no data.
publishes() {
  rule "$1-put" ingress "put" "$2"
  rule "$1-listened" egress "declare_subscriber" "${3:-$2}"
}

# The agent role for defender ID (or "*" for the fleet role), rules named after USER.
agent_role() {
  local user="$1" id="$2"
  publishes "$user" "agent/$id/announce agent/$id/ack agent/$id/command agent/$id/alarms" \
    "agent/*/announce agent/*/ack agent/*/command agent/*/alarms"
  rule "$user-hear" ingress "declare_subscriber" "lease/$id pose/$id intruder sim/world"
  rule "$user-heard" egress "put" "lease/$id pose/$id intruder sim/world"
  rule "$user-serve" ingress "declare_queryable reply" "agent/$id/state"
  rule "$user-asked" egress "query" "agent/*/state"
  rule "$user-alive" ingress "liveliness_token" "alive/agent/$id"
  role "$user" "$user-put" "$user-listened" "$user-hear" "$user-heard" "$user-serve" "$user-asked" \
    "$user-alive"
}

for user in "${users[@]}"; do
  case "$user" in
    coordinator)
      publishes coordinator "lease/* plan alarms"
      rule coordinator-hear ingress "declare_subscriber" "agent/*/announce agent/*/ack agent/*/alarms intruder pose/* sim/world lateness/* sim/clock"
      rule coordinator-heard egress "put" "agent/*/announce agent/*/ack agent/*/alarms intruder pose/* sim/world lateness/* sim/clock"
      rule coordinator-serve ingress "declare_queryable reply" "plan lease/* status forget/*"
      rule coordinator-asked egress "query" "plan lease/* status forget/*"
      rule coordinator-ask ingress "query" "agent/*/state status"
      rule coordinator-answered egress "reply" "agent/*/state status"
      rule coordinator-watch ingress "declare_liveliness_subscriber liveliness_query" \
        "alive/agent/* alive/coordinator/*"
      rule coordinator-watched egress "liveliness_token" "alive/agent/* alive/coordinator/*"
      rule coordinator-alive ingress "liveliness_token" "alive/coordinator/*"
      role coordinator coordinator-put coordinator-listened coordinator-hear coordinator-heard coordinator-serve \
        coordinator-asked coordinator-ask coordinator-answered coordinator-watch coordinator-watched \
        coordinator-alive
      ;;
    sim)
      publishes sim "intruder pose/* sim/world lateness/* sim/clock sim/report"
      rule sim-hear ingress "declare_subscriber" "agent/*/command agent/*/ack lease/* alarms"
      rule sim-heard egress "put" "agent/*/command agent/*/ack lease/* alarms"
      rule sim-ask ingress "query" "plan lease/* status agent/*/state"
      rule sim-answered egress "reply" "plan lease/* status agent/*/state"
      rule sim-watch ingress "declare_liveliness_subscriber liveliness_query" "alive/agent/*"
      rule sim-watched egress "liveliness_token" "alive/agent/*"
      rule sim-alive ingress "liveliness_token" "alive/sim"
      role sim sim-put sim-listened sim-hear sim-heard sim-ask sim-answered sim-watch sim-watched sim-alive
      ;;
    tracker)
      publishes tracker "intruder"
      role tracker tracker-put tracker-listened
      ;;
    observer)
      rule observer-hear ingress "declare_subscriber" "**"
      rule observer-heard egress "put" "**"
      rule observer-ask ingress "query" "status plan lease/* agent/*/state forget/*"
      rule observer-answered egress "reply" "status plan lease/* agent/*/state forget/*"
      rule observer-watch ingress "declare_liveliness_subscriber liveliness_query" "alive/**"
      rule observer-watched egress "liveliness_token" "alive/**"
      role observer observer-hear observer-heard observer-ask observer-answered observer-watch \
        observer-watched
      ;;
    fleet) agent_role fleet "*" ;;
    router)
      rule router-in ingress "put delete declare_subscriber query declare_queryable reply liveliness_token declare_liveliness_subscriber liveliness_query" "**"
      rule router-out egress "put delete declare_subscriber query declare_queryable reply liveliness_token declare_liveliness_subscriber liveliness_query" "**"
      role router router-in router-out
      # The login goes one way: a router that accepts a link learns the other's user name, but
      # one that opened it learns only the certificate it checked. So the same role also goes to
      # the peer whose certificate (checked against the CA) names the router: the CN of
      # make-dev-certs.sh's router.pem, which no user may take.
      subjects="$subjects      { id: \"router-peer\", cert_common_names: [\"perimeter-router\"], link_protocols: [$protocols] },
"
      policies="${policies%"      { id: \"router\", subjects: [\"router\"],"*}      { id: \"router\", subjects: [\"router\", \"router-peer\"], rules: [\"router-in\", \"router-out\"] },
"
      ;;
    *) case "$roles" in *" $user "*) ;; *) agent_role "$user" "$user" ;; esac ;;
  esac
done

endpoints=""
for l in "${listens[@]}"; do endpoints="$endpoints\"$l\", "; done
connect=""
own_login=""
if [ ${#connects[@]} -gt 0 ]; then
  for c in "${connects[@]}"; do connect="$connect\"$c\", "; done
  connect="
  connect: { endpoints: [${connect%, }] },"
  own_login=" user: \"router\", password: \"$router_password\","
fi

config="// Generated by deploy/zenoh/make-router-config.sh for site \"$site\" and the users of
// credentials.txt: regenerate it rather than editing it (docs/deploy.md).
{
  mode: \"router\",
  listen: { endpoints: [${endpoints%, }] },$connect
  scouting: { multicast: { enabled: false } },
  transport: {
    link: {
      // Clients notice a lost router within 3 s and reconnect by themselves.
      tx: { lease: 3000, keep_alive: 4 },
      tls: {
        root_ca_certificate: \"$prefix/ca.pem\",
        listen_certificate: \"$prefix/router.pem\",
        listen_private_key: \"$prefix/router.key\",
        enable_mtls: $mtls,
      },
    },
    auth: { usrpwd: {$own_login dictionary_file: \"$prefix/credentials.txt\" } },
  },
  access_control: {
    enabled: true,
    default_permission: \"deny\",
    rules: [
$rules    ],
    subjects: [
$subjects    ],
    policies: [
$policies    ],
  },
}"

if [ "$output" = "-" ]; then
  printf '%s\n' "$config"
else
  printf '%s\n' "$config" >"$output"
fi

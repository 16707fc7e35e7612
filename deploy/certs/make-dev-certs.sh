#!/usr/bin/env bash
# Development PKI and credentials for a secured perimeter deployment, made with openssl.
#
# Writes into OUT_DIR (default: deploy/secrets, which git ignores):
#   ca.pem, ca.key            a development certificate authority (never use it in production)
#   router.pem, router.key    the router's certificate: SAN 127.0.0.1, localhost,
#                             perimeter-router (the containers' name for it), and every
#                             --host NAME / --ip ADDR given (the names clients connect to; every
#                             router of a mesh shares this certificate, so name them all)
#   clients/USER.pem, .key    with --client-certs: one client certificate per user (CN = USER),
#                             for mutual TLS (see docs/deploy.md)
#   credentials.txt           `user:password` per line, random passwords: the roles coordinator,
#                             sim, tracker and observer, one user per defender id, and with
#                             --fleet the shared `fleet` user, with --mesh the `router` user
#                             (the login routers of a mesh give each other)
#
# Usage: make-dev-certs.sh [-o OUT_DIR] [--host NAME]... [--ip ADDR]... [--agents "d1 d2 ..."]
#                          [--fleet] [--mesh] [--client-certs] [--days N] [--new-ca] [--new-passwords]
#
# Re-running it is safe: an existing CA is kept (unless --new-ca), the router certificate is
# re-issued with the SANs given, and an existing credentials.txt keeps its passwords (new users
# are appended) unless --new-passwords, which rotates every password (docs/deploy.md).
set -euo pipefail

out="deploy/secrets"
hosts=()
ips=()
agents="d1 d2 d3 d4 d5 d6 d7 d8 d9"
fleet=false
mesh=false
client_certs=false
days=365
new_ca=false
new_passwords=false

die() { echo "make-dev-certs.sh: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    -o|--out) out="${2:?-o needs a directory}"; shift 2 ;;
    --host) hosts+=("${2:?--host needs a name}"); shift 2 ;;
    --ip) ips+=("${2:?--ip needs an address}"); shift 2 ;;
    --agents) agents="${2?--agents needs a list}"; shift 2 ;;
    --fleet) fleet=true; shift ;;
    --mesh) mesh=true; shift ;;
    --client-certs) client_certs=true; shift ;;
    --days) days="${2:?--days needs a number}"; shift 2 ;;
    --new-ca) new_ca=true; shift ;;
    --new-passwords) new_passwords=true; shift ;;
    -h|--help) sed -n '2,/^set -e/{/^set -e/!p}' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

command -v openssl >/dev/null || die "openssl is not installed"
[[ "$days" =~ ^[1-9][0-9]*$ ]] || die "--days must be a positive number of days, got '$days'"
valid_name() { [[ "$1" =~ ^[A-Za-z0-9_-]{1,64}$ ]]; }
reserved="coordinator sim tracker observer fleet router perimeter-router"
for id in $agents; do
  valid_name "$id" || die "agent id '$id' is not a valid name (letters, digits, '_' and '-')"
  for role in $reserved; do
    [ "$id" != "$role" ] || die "agent id '$id' is a reserved role name"
  done
done
for h in "${hosts[@]+"${hosts[@]}"}"; do
  [[ "$h" =~ ^[A-Za-z0-9.-]+$ ]] || die "--host '$h' is not a DNS name"
done
for ip in "${ips[@]+"${ips[@]}"}"; do
  [[ "$ip" =~ ^[0-9a-fA-F:.]+$ ]] || die "--ip '$ip' is not an IP address"
done

mkdir -p "$out"
umask 077
cd "$out"

# EC P-256 keys in PKCS#8, which rustls (Zenoh's TLS) reads.
new_key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

if [ ! -f ca.pem ] || [ ! -f ca.key ] || [ "$new_ca" = true ]; then
  new_key ca.key
  openssl req -x509 -new -key ca.key -sha256 -days "$days" -subj "/CN=perimeter development CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out ca.pem 2>/dev/null
fi

# Signs CSR $1 into certificate $2 with the extensions in file $3.
sign() {
  openssl x509 -req -in "$1" -CA ca.pem -CAkey ca.key -CAcreateserial -sha256 -days "$days" \
    -extfile "$3" -out "$2" 2>/dev/null
}

san="IP:127.0.0.1,DNS:localhost,DNS:perimeter-router"
for h in "${hosts[@]+"${hosts[@]}"}"; do san="$san,DNS:$h"; done
for ip in "${ips[@]+"${ips[@]}"}"; do san="$san,IP:$ip"; done
new_key router.key
openssl req -new -key router.key -subj "/CN=perimeter-router" -out router.csr 2>/dev/null
printf 'basicConstraints=CA:FALSE\nkeyUsage=digitalSignature\nextendedKeyUsage=serverAuth\nsubjectAltName=%s\n' \
  "$san" >router.ext
sign router.csr router.pem router.ext
rm -f router.csr router.ext

roles="coordinator sim tracker observer"
[ "$fleet" = true ] && roles="$roles fleet"
[ "$mesh" = true ] && roles="$roles router"
users="$roles $agents"

touch credentials.txt
[ "$new_passwords" = true ] && : >credentials.txt
for user in $users; do
  if ! grep -q "^$user:" credentials.txt; then
    echo "$user:$(openssl rand -hex 16)" >>credentials.txt
  fi
done

if [ "$client_certs" = true ]; then
  mkdir -p clients
  printf 'basicConstraints=CA:FALSE\nkeyUsage=digitalSignature\nextendedKeyUsage=clientAuth\n' >clients/client.ext
  for user in $users; do
    new_key "clients/$user.key"
    openssl req -new -key "clients/$user.key" -subj "/CN=$user" -out "clients/$user.csr" 2>/dev/null
    sign "clients/$user.csr" "clients/$user.pem" clients/client.ext
    rm -f "clients/$user.csr"
  done
  rm -f clients/client.ext
fi
rm -f ca.srl
chmod 644 ca.pem router.pem
echo "wrote $(pwd): ca.pem, router.pem (SAN $san), credentials.txt ($(wc -l <credentials.txt) users)$([ "$client_certs" = true ] && echo ', clients/')"

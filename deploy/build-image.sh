#!/usr/bin/env bash
# Builds the runtime image from local parts only, for an engine that cannot pull anything (no
# registry): the release binary (stripped of its debug sections), exactly the shared libraries
# `ldd` lists for it, bash and its libraries for the health check, minimal /etc files (the
# image's user 10001, name resolution by files then DNS), the scenarios and the role templates
# of deploy/zenoh/, laid out in a fresh build context and built FROM scratch with
# deploy/Dockerfile.scratch. Users with a registry can use the two-stage deploy/Dockerfile.
#
# Usage: deploy/build-image.sh [--tag TAG] [--binary FILE]
#   --tag TAG      the image's name (default: $PERIMETER_IMAGE, else perimeter:dev, the image
#                  deploy/compose.yaml runs)
#   --binary FILE  package this binary as it is (default: target/release/perimeter, built first
#                  by `cargo build --release --workspace --bin perimeter --examples`, which does
#                  nothing when it is current, also right after the README's `cargo test
#                  --release --workspace`: see below)
#
# Prints the image's size at the end. The binary must be linked for this machine's C library:
# its libraries are copied from here.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
tag="${PERIMETER_IMAGE:-perimeter:dev}"
binary=""

die() { echo "build-image.sh: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --tag) tag="${2:?--tag needs an image name}"; shift 2 ;;
    --binary) binary="${2:?--binary needs a file}"; shift 2 ;;
    -h|--help) sed -n '2,/^set -e/{/^set -e/!p}' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

command -v docker >/dev/null || die "docker is not installed"
command -v ldd >/dev/null || die "ldd is not installed (package libc-bin)"
docker info >/dev/null 2>&1 || die "cannot reach the Docker daemon (is it running, and may this user use it?)"

if [ -z "$binary" ]; then
  binary="$root/target/release/perimeter"
  if command -v cargo >/dev/null; then
    # The features of the dependencies as `cargo test --release --workspace` resolves them, so
    # that what the tests built is reused (and the tests find it current afterwards): those of
    # every member (--workspace), and those their dev-dependencies enable (sim's `fixtures`, the
    # regex features of criterion and proptest), which cargo adds only when it builds a target
    # that needs the dev-dependencies: tests, benches or, cheapest, the examples.
    build=(cargo build --release --workspace --bin perimeter --examples)
    (cd "$root" && "${build[@]}") || die "${build[*]} failed"
  elif [ ! -x "$binary" ]; then
    die "$binary is missing and cargo is not installed to build it"
  fi
fi
[ -x "$binary" ] || die "$binary is not an executable file"

context="$(mktemp -d)"
trap 'rm -rf "$context"' EXIT
rootfs="$context/rootfs"
mkdir -p "$rootfs/usr/local/bin" "$rootfs/bin" "$rootfs/etc/perimeter/scenarios" \
  "$rootfs/etc/perimeter/zenoh" "$rootfs/var/lib/perimeter" "$rootfs/tmp"

# The binary without its debug sections (a tenth of the size; the code is the same).
if command -v strip >/dev/null; then
  strip -o "$rootfs/usr/local/bin/perimeter" "$binary"
else
  echo "build-image.sh: strip (binutils) is not installed: the binary goes in with its debug sections" >&2
  cp "$binary" "$rootfs/usr/local/bin/perimeter"
fi
cp "$(command -v bash)" "$rootfs/bin/bash"

# copy_libraries FILE: every shared library the dynamic loader resolves for FILE, and the
# loader itself, at the same paths in the image.
copy_libraries() {
  local line path
  while read -r line; do # (read drops ldd's leading tab)
    case "$line" in
      *"not found"*) die "ldd $1: $line" ;;
      *"=> /"*) path="${line#*=> }"; path="${path%% (*}" ;;
      /*) path="${line%% (*}" ;;
      *) continue ;; # linux-vdso, statically linked, ...
    esac
    mkdir -p "$rootfs$(dirname "$path")"
    cp -L "$path" "$rootfs$path"
  done < <(ldd "$1")
}
copy_libraries "$binary"
copy_libraries "$rootfs/bin/bash"

printf 'root:x:0:0:root:/root:/sbin/nologin\nperimeter:x:10001:10001:perimeter:/var/lib/perimeter:/sbin/nologin\n' \
  >"$rootfs/etc/passwd"
printf 'root:x:0:\nperimeter:x:10001:\n' >"$rootfs/etc/group"
printf 'passwd: files\ngroup: files\nhosts: files dns\n' >"$rootfs/etc/nsswitch.conf"
cp "$root"/scenarios/*.toml "$rootfs/etc/perimeter/scenarios/"
cp "$root"/deploy/zenoh/client-*.json5 "$rootfs/etc/perimeter/zenoh/"
chmod 1777 "$rootfs/tmp"
chown -R 10001:10001 "$rootfs/var/lib/perimeter" 2>/dev/null || true
cp "$root/deploy/Dockerfile.scratch" "$context/Dockerfile"

version="$("$rootfs/usr/local/bin/perimeter" --version 2>/dev/null | awk '{print $2}')" ||
  die "the binary does not run here: $binary"
revision="$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)"

# Without buildx the client's BuildKit path is missing: use the classic builder, which builds
# FROM scratch just as well.
if ! docker buildx version >/dev/null 2>&1; then export DOCKER_BUILDKIT=0; fi
previous="$(docker image inspect --format '{{.Id}}' "$tag" 2>/dev/null || true)"
docker build --quiet --tag "$tag" \
  --label "org.opencontainers.image.title=perimeter" \
  --label "org.opencontainers.image.version=$version" \
  --label "org.opencontainers.image.revision=$revision" \
  "$context" >/dev/null 2>"$context/build.log" || { cat "$context/build.log" >&2; die "docker build failed"; }

# The image this tag named before is left without a name: remove it, unless a container or
# another tag still uses it.
if [ -n "$previous" ] && [ "$previous" != "$(docker image inspect --format '{{.Id}}' "$tag")" ]; then
  docker rmi "$previous" >/dev/null 2>&1 || true
fi
size="$(docker image inspect --format '{{.Size}}' "$tag")"
echo "built $tag (perimeter $version, $revision): $((size / 1000000)) MB ($size bytes)"

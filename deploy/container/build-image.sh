#!/bin/bash
# Builds Hotfire's container image (deploy/Dockerfile) without a Docker engine: buildah with the
# vfs storage driver and chroot isolation, which work as root on this project's machines.
#   deploy/container/build-image.sh [--tag localhost/hotfire:0.1.0] [--jobs 2]
# First makes the Debian base image if podman does not have it (no registry is reachable here):
# mmdebstrap --variant=minbase bookworm from Debian's archive, imported as
# docker.io/library/debian:bookworm. --format docker keeps the HEALTHCHECK (OCI drops it).
# Prints how long each step took; the image build compiles Hotfire inside (about 20 min on 2
# cores, docs/container.md).
set -euo pipefail

here="$(cd "$(dirname "$0")/../.." && pwd)"
tag=localhost/hotfire:0.1.0
jobs=2
while (($#)); do
  case "$1" in
    --tag) tag="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    *) echo "build-image: unknown argument '$1' (known: --tag NAME, --jobs N)" >&2; exit 2 ;;
  esac
done
base=docker.io/library/debian:bookworm
storage=(--storage-driver vfs)

step_start=0
step() { step_start=$SECONDS; echo "build-image: $*" >&2; }
done_step() { echo "build-image:   took $((SECONDS - step_start)) s" >&2; }

# The container tools (Debian packages), when missing.
missing=()
for p in mmdebstrap buildah podman runc; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  step "installing ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  done_step
fi

if ! podman "${storage[@]}" image exists "$base"; then
  step "making the base image $base (mmdebstrap --variant=minbase bookworm)"
  tmp="$(mktemp -d)"
  trap 'rm -rf "$tmp"' EXIT
  mmdebstrap --quiet --variant=minbase bookworm "$tmp/bookworm-minbase.tar" http://deb.debian.org/debian
  podman "${storage[@]}" import "$tmp/bookworm-minbase.tar" "$base" >/dev/null
  rm -rf "$tmp"
  trap - EXIT
  done_step
fi

# The host's CA bundle, for npm ci inside the build where a TLS-inspecting proxy sits between
# this machine and the npm registry (a build secret: in no layer of the image).
secret=()
ca_bundle="${HOTFIRE_BUILD_CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}"
[[ -f $ca_bundle ]] && secret=(--secret "id=ca_bundle,src=$ca_bundle")

revision="$(git -C "$here" describe --always --dirty 2>/dev/null || echo unknown)"
step "building $tag ($revision) from deploy/Dockerfile (-j$jobs)"
nice -n 10 buildah "${storage[@]}" bud --isolation chroot --format docker --layers "${secret[@]}" \
  --build-arg JOBS="$jobs" --build-arg HOTFIRE_REVISION="$revision" \
  --build-arg HOTFIRE_CREATED="$(date -u +%Y-%m-%dT%H:%M:%SZ)" -f "$here/deploy/Dockerfile" -t "$tag" "$here"
done_step

size="$(podman "${storage[@]}" image inspect --format '{{.Size}}' "$tag")"
echo "build-image: $tag: $((size / 1000000)) MB ($size bytes)" >&2

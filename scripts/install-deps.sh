#!/usr/bin/env bash
# Installs the Debian 12 packages Hotfire needs to build, test and plot, when they are missing.
# Usage: scripts/install-deps.sh [--bench | --build-only]   (needs root for apt-get; does nothing if all present)
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev libabsl-dev libprotobuf-dev protobuf-compiler
  libgtest-dev libgmock-dev libbenchmark-dev
  libgrpc++-dev protobuf-compiler-grpc libssl-dev
  python3-matplotlib python3-numpy
  prometheus-cpp-dev prometheus
  python3-grpcio python3-protobuf python3-pandas openssl
  python3-setuptools python3-wheel python3-build python3-packaging python3-venv python3-pip mypy
  yamllint python3-yaml
  libcivetweb-dev chromium
  nginx
  clang-14 libfuzzer-14-dev
  libsqlite3-dev sqlite3
  libcli11-dev dpkg-dev file systemd
  libhdf5-dev python3-h5py
)
# dpkg-dev (dpkg-shlibdeps) and file: CPack's Debian packages (scripts/build-packages.sh);
# systemd: systemd-analyze, with which the tests verify the packaged units.
# libhdf5-dev: HDF5 recordings (docs/recordings.md); python3-h5py: scripts/csv_to_hdf5.py.
# --build-only (the container image's build stage, deploy/Dockerfile): only what compiling,
# installing and packaging the programs needs, and npm ci of the page only; no test, plotting,
# Prometheus or browser packages.
npm_dirs=(clients/dashboard/web tests/dashboard)
if [[ ${1:-} == --build-only ]]; then
  packages=(cmake ninja-build g++ pkg-config ccache libeigen3-dev libabsl-dev libprotobuf-dev protobuf-compiler
            libgrpc++-dev protobuf-compiler-grpc libssl-dev prometheus-cpp-dev libcivetweb-dev libsqlite3-dev
            libcli11-dev dpkg-dev file libhdf5-dev)
  npm_dirs=(clients/dashboard/web)
fi
# npm for the dashboard's front-end packages: Debian's unless a node with npm is already there.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}" >&2
  if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The dashboard's page needs uPlot and its browser test playwright-core, both pinned by
# package-lock.json files (npm ci: exactly the locked versions; node_modules is never committed).
# Debian's nodejs/npm, or a newer node already on the machine, both do.
here="$(cd "$(dirname "$0")/.." && pwd)"
for dir in "${npm_dirs[@]}"; do
  [[ -f $here/$dir/package-lock.json ]] || continue  # not copied in (the image's first build step)
  if [[ ! -d $here/$dir/node_modules ]] || [[ $here/$dir/package-lock.json -nt $here/$dir/node_modules ]]; then
    echo "install-deps: npm ci in $dir" >&2
    (cd "$here/$dir" && npm ci --ignore-scripts --no-audit --no-fund >/dev/null)
  fi
done

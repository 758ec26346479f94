#!/usr/bin/env bash
# Builds Hotfire's Debian packages (docs/install.md): hotfire (the CLI), hotfired (the service,
# its health probe and systemd unit) and hotfire-dashboard, with CPack from a build of its own.
#   scripts/build-packages.sh [--build-type Release|RelWithDebInfo] [--build-dir DIR] [--out DIR] [--jobs N]
# Defaults: Release, build-packages/, out/packages/, -j$(nproc). Tests and benchmarks are not
# built. Prints the packages made, each with its Depends (computed by dpkg-shlibdeps).
# Needs the build's packages plus dpkg-dev and file (scripts/install-deps.sh --build-only).
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
build_type=Release
build_dir="$here/build-packages"
out="$here/out/packages"
jobs="$(nproc)"
while (($#)); do
  case "$1" in
    --build-type) build_type="$2"; shift 2 ;;
    --build-dir) build_dir="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    *) echo "build-packages: unknown argument '$1' (known: --build-type Release|RelWithDebInfo, --build-dir DIR, --out DIR, --jobs N)" >&2
       exit 2 ;;
  esac
done
case "$build_type" in
  Release | RelWithDebInfo) ;;
  *) echo "build-packages: --build-type is '$build_type'; packages are Release or RelWithDebInfo" >&2; exit 2 ;;
esac
for tool in dpkg-shlibdeps file cpack; do
  command -v "$tool" >/dev/null || { echo "build-packages: '$tool' is missing: run scripts/install-deps.sh --build-only" >&2; exit 1; }
done
[[ -f $here/clients/dashboard/web/node_modules/uplot/dist/uPlot.iife.min.js ]] ||
  { echo "build-packages: uPlot is missing in clients/dashboard/web/node_modules: run scripts/install-deps.sh" >&2; exit 1; }

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$here" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" "${launcher[@]}" \
      -DHOTFIRE_BUILD_TESTS=OFF -DHOTFIRE_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build_dir" -j"$jobs"
mkdir -p "$out"
rm -f "$out"/hotfire_*.deb "$out"/hotfired_*.deb "$out"/hotfire-dashboard_*.deb  # an earlier version's
(cd "$build_dir" && cpack -G DEB -B "$out" >/dev/null)
rm -rf "$out/_CPack_Packages"
for deb in "$out"/*.deb; do
  echo "$deb"
  echo "  Depends: $(dpkg-deb -f "$deb" Depends)"
done

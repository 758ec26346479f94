#!/usr/bin/env bash
# Generates the Python client's stubs without CMake (what the hotfire_python_stubs target does):
#   clients/python/generate_stubs.sh [OUT_DIR]     default OUT_DIR: build/clients/python/generated
# Needs protoc and Debian's gRPC Python plugin (apt-get install protobuf-compiler protobuf-compiler-grpc).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=${1:-$repo/build/clients/python/generated}
plugin=$(command -v grpc_python_plugin || true)
if [[ -z $plugin ]]; then
  echo "generate_stubs: grpc_python_plugin not found (apt-get install protobuf-compiler-grpc)" >&2
  exit 1
fi
mkdir -p "$out"
protoc -I "$repo/proto" --python_out="$out" --grpc_python_out="$out" \
  --plugin=protoc-gen-grpc_python="$plugin" "$repo"/proto/hotfire/v1/*.proto
echo "$out"

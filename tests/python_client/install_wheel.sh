#!/bin/sh
# The Python client's tests' fixture (ctest python_client.install_wheel): a fresh virtual
# environment VENV with Debian's site packages (python3-grpcio, -protobuf, -numpy, -pandas) and
# the wheel WHEEL installed into it as a bench host would: offline, without its dependencies.
#   install_wheel.sh SYSTEM_PYTHON VENV WHEEL
set -eu
python=$1 venv=$2 wheel=$3
[ -f "$wheel" ] || { echo "install_wheel: $wheel not found (cmake --build build --target hotfire_python_wheel)" >&2; exit 1; }
rm -rf "$venv"
"$python" -m venv --system-site-packages "$venv"
"$venv/bin/pip" install --no-deps --no-index --no-cache-dir --disable-pip-version-check --quiet "$wheel"
"$venv/bin/pip" show --disable-pip-version-check hotfire-client

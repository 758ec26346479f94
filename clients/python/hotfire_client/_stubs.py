"""The generated stubs of proto/hotfire/v1 (messages and the SessionService client), as the
package's own modules: hotfire_client._proto.hotfire.v1.*_pb2 and *_pb2_grpc.

They are generated, never committed: clients/python/build_wheel.py (the CMake target
hotfire_python_wheel, part of the normal build) writes them into the wheel, inside this package,
so an installed hotfire-client needs no PYTHONPATH and installs no top-level `hotfire` package.
The source tree (clients/python/hotfire_client) has none: install the wheel (clients/python/README.md).
"""

import os

try:
    from ._proto.hotfire.v1 import run_config_pb2, session_service_pb2, session_service_pb2_grpc
except ImportError as e:  # the sources imported directly, not the built package
    raise ImportError(
        "hotfire_client: the generated stubs (hotfire_client._proto.hotfire.v1) are missing from %s: "
        "this is the source tree, not the built package. Build the wheel (`cmake --build build`, or "
        "clients/python/build_wheel.py) and install it into a virtual environment: `pip install --no-deps "
        "--no-index build/clients/python/dist/hotfire_client-*.whl` (clients/python/README.md). (%s)"
        % (os.path.dirname(os.path.abspath(__file__)), e)) from None

__all__ = ["run_config_pb2", "session_service_pb2", "session_service_pb2_grpc"]

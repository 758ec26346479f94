"""Finds and imports the generated stubs of proto/hotfire/v1 (hotfire.v1.*_pb2, *_pb2_grpc).

The stubs are generated, never committed: by the CMake target `hotfire_python_stubs` into
build/clients/python/generated, or by clients/python/generate_stubs.sh into any directory. They
are found, in this order: already importable (PYTHONPATH), the directory named by the
environment variable HOTFIRE_PYTHON_STUBS, then the repository's default build directory.
"""

import importlib
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
_DEFAULT_DIR = os.path.normpath(os.path.join(_HERE, "..", "..", "..", "build", "clients", "python",
                                             "generated"))


def _import_all():
    run_config = importlib.import_module("hotfire.v1.run_config_pb2")
    service = importlib.import_module("hotfire.v1.session_service_pb2")
    service_grpc = importlib.import_module("hotfire.v1.session_service_pb2_grpc")
    return run_config, service, service_grpc


def _load():
    try:
        return _import_all()
    except ImportError:
        pass
    tried = []
    for directory in (os.environ.get("HOTFIRE_PYTHON_STUBS"), _DEFAULT_DIR):
        if not directory:
            continue
        tried.append(directory)
        if os.path.isfile(os.path.join(directory, "hotfire", "v1", "session_service_pb2.py")):
            sys.path.insert(0, directory)
            importlib.invalidate_caches()
            return _import_all()
    raise ImportError(
        "hotfire_client: the generated stubs (hotfire/v1/session_service_pb2.py) were not found "
        "on sys.path nor in " + (", ".join(tried) or "HOTFIRE_PYTHON_STUBS (unset)") +
        ". Generate them with `cmake --build build --target hotfire_python_stubs` or "
        "`clients/python/generate_stubs.sh DIR`, then set HOTFIRE_PYTHON_STUBS=DIR or add DIR "
        "to PYTHONPATH.")


run_config_pb2, session_service_pb2, session_service_pb2_grpc = _load()

# The Python client's wheel, hotfire-client (clients/python/pyproject.toml), built into the build
# tree as part of `cmake --build`: build/clients/python/dist/hotfire_client-<PROJECT_VERSION>-py3-none-any.whl.
# clients/python/build_wheel.py assembles the package in build/clients/python/package (the sources
# are never written to): the modules of hotfire_client/, the stubs that protoc and Debian's gRPC
# Python plugin (/usr/bin/grpc_python_plugin, protobuf-compiler-grpc) generate from
# proto/hotfire/v1/*.proto, namespaced as hotfire_client._proto.hotfire.v1, and _version.py with
# PROJECT_VERSION; then `python3 -m build --no-isolation --wheel`, offline, with Debian's
# setuptools, wheel and build (python3-setuptools, python3-wheel, python3-build).
find_program(HOTFIRE_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(NOT HOTFIRE_GRPC_PYTHON_PLUGIN)
  message(WARNING "grpc_python_plugin not found: the Python client's wheel is not built (scripts/install-deps.sh)")
  return()
endif()
# Debian's interpreter by its path: the first python3 on PATH may be another without Debian's packages.
set(HOTFIRE_SYSTEM_PYTHON /usr/bin/python3 CACHE FILEPATH "The Python that builds the client's wheel and its venv")
execute_process(COMMAND ${HOTFIRE_SYSTEM_PYTHON} -c "import build, setuptools, wheel, venv, ensurepip"
                RESULT_VARIABLE wheel_tools_missing OUTPUT_QUIET ERROR_QUIET)
if(wheel_tools_missing)
  message(WARNING "${HOTFIRE_SYSTEM_PYTHON} lacks build/setuptools/wheel/venv: the Python client's wheel is not "
                  "built (scripts/install-deps.sh installs python3-build python3-setuptools python3-wheel python3-venv)")
  return()
endif()

set(stage ${CMAKE_CURRENT_BINARY_DIR}/package)
set(dist ${CMAKE_CURRENT_BINARY_DIR}/dist)
set(HOTFIRE_PYTHON_WHEEL ${dist}/hotfire_client-${PROJECT_VERSION}-py3-none-any.whl CACHE INTERNAL
    "The Python client's wheel")
set(HOTFIRE_PYTHON_PACKAGE_DIR ${stage} CACHE INTERNAL "The directory the Python client's wheel is built from")
file(GLOB protos CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/proto/hotfire/v1/*.proto)
file(GLOB modules CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hotfire_client/*.py)
add_custom_command(
  OUTPUT ${HOTFIRE_PYTHON_WHEEL}
  COMMAND ${HOTFIRE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/build_wheel.py --version ${PROJECT_VERSION}
          --stage ${stage} --dist ${dist} --protoc $<TARGET_FILE:protobuf::protoc>
          --grpc_python_plugin ${HOTFIRE_GRPC_PYTHON_PLUGIN} --proto_dir ${PROJECT_SOURCE_DIR}/proto
          --license ${PROJECT_SOURCE_DIR}/LICENSE
  DEPENDS build_wheel.py pyproject.toml README.md hotfire_client/py.typed ${modules} ${protos}
          ${PROJECT_SOURCE_DIR}/LICENSE
  COMMENT "Building the Python client's wheel ${HOTFIRE_PYTHON_WHEEL}"
  VERBATIM)
add_custom_target(hotfire_python_wheel ALL DEPENDS ${HOTFIRE_PYTHON_WHEEL})

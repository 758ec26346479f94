# The Python client's generated stubs: protoc's Python messages and gRPC's Python plugin (Debian's
# /usr/bin/grpc_python_plugin, from protobuf-compiler-grpc) run on proto/hotfire/v1/*.proto into
# the build tree, never into the sources. The package (clients/python/hotfire_client) imports
# them as `hotfire.v1.*_pb2`; see clients/python/README.md for how it finds them.
find_program(HOTFIRE_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(NOT HOTFIRE_GRPC_PYTHON_PLUGIN)
  message(STATUS "grpc_python_plugin not found: the Python client's stubs are not generated")
  return()
endif()

set(HOTFIRE_PYTHON_STUBS_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated CACHE INTERNAL
    "Where the Python client's generated stubs are written")
file(GLOB HOTFIRE_PYTHON_PROTOS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/proto/hotfire/v1/*.proto)
set(stub_outputs)
foreach(proto ${HOTFIRE_PYTHON_PROTOS})
  get_filename_component(stem ${proto} NAME_WE)
  list(APPEND stub_outputs ${HOTFIRE_PYTHON_STUBS_DIR}/hotfire/v1/${stem}_pb2.py
                           ${HOTFIRE_PYTHON_STUBS_DIR}/hotfire/v1/${stem}_pb2_grpc.py)
endforeach()
add_custom_command(
  OUTPUT ${stub_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${HOTFIRE_PYTHON_STUBS_DIR}
  COMMAND protobuf::protoc -I ${PROJECT_SOURCE_DIR}/proto
          --python_out=${HOTFIRE_PYTHON_STUBS_DIR}
          --grpc_python_out=${HOTFIRE_PYTHON_STUBS_DIR}
          --plugin=protoc-gen-grpc_python=${HOTFIRE_GRPC_PYTHON_PLUGIN}
          ${HOTFIRE_PYTHON_PROTOS}
  DEPENDS ${HOTFIRE_PYTHON_PROTOS}
  COMMENT "Generating the Python client's stubs in ${HOTFIRE_PYTHON_STUBS_DIR}"
  VERBATIM)
add_custom_target(hotfire_python_stubs ALL DEPENDS ${stub_outputs})

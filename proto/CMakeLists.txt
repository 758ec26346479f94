# hotfire::proto: the messages of proto/hotfire/v1/*.proto (protobuf only). Linked by the formats
# library, the server and the clients; never by hotfire::core.
# hotfire::grpc_service: the gRPC stubs of the services in them, for the server and the clients.
file(GLOB HOTFIRE_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hotfire/v1/*.proto)
add_library(hotfire_proto ${HOTFIRE_PROTOS})
add_library(hotfire::proto ALIAS hotfire_proto)
target_compile_features(hotfire_proto PUBLIC cxx_std_20)
target_link_libraries(hotfire_proto PUBLIC protobuf::libprotobuf)
target_include_directories(hotfire_proto PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)  # exported: cmake/HotfireExport.cmake
protobuf_generate(TARGET hotfire_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

set(HOTFIRE_SERVICE_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/hotfire/v1/session_service.proto)
add_library(hotfire_grpc_service)
add_library(hotfire::grpc_service ALIAS hotfire_grpc_service)
target_link_libraries(hotfire_grpc_service PUBLIC hotfire_proto gRPC::grpc++)
protobuf_generate(TARGET hotfire_grpc_service LANGUAGE grpc
                  PROTOS ${HOTFIRE_SERVICE_PROTOS}
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

foreach(target hotfire_proto hotfire_grpc_service)
  if(HOTFIRE_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
endforeach()

# hotfire::grpc_std: the standard gRPC protocols hotfired serves through gRPC's own
# implementations (grpc.health.v1, and the list-services subset of grpc.reflection.v1alpha),
# compiled for the clients that call them: hotfire-health-probe and the process tests. Not for
# programs that link gRPC::grpc++_reflection (it defines the same reflection messages).
set(HOTFIRE_GRPC_STD_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto
                            ${CMAKE_CURRENT_SOURCE_DIR}/grpc/reflection/v1alpha/reflection.proto)
add_library(hotfire_grpc_std ${HOTFIRE_GRPC_STD_PROTOS})
add_library(hotfire::grpc_std ALIAS hotfire_grpc_std)
target_compile_features(hotfire_grpc_std PUBLIC cxx_std_20)
target_link_libraries(hotfire_grpc_std PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(hotfire_grpc_std PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET hotfire_grpc_std LANGUAGE cpp
                  PROTOS ${HOTFIRE_GRPC_STD_PROTOS}
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET hotfire_grpc_std LANGUAGE grpc
                  PROTOS ${HOTFIRE_GRPC_STD_PROTOS}
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
if(HOTFIRE_SANITIZE)
  target_compile_options(hotfire_grpc_std PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(hotfire_grpc_std PUBLIC -fsanitize=address,undefined)
endif()

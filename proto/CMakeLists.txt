# hotfire::proto: the messages of proto/hotfire/v1/*.proto (protobuf only). Linked by the formats
# library, the server and the clients; never by hotfire::core.
# hotfire::grpc_service: the gRPC stubs of the services in them, for the server and the clients.
file(GLOB HOTFIRE_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hotfire/v1/*.proto)
add_library(hotfire_proto ${HOTFIRE_PROTOS})
add_library(hotfire::proto ALIAS hotfire_proto)
target_compile_features(hotfire_proto PUBLIC cxx_std_20)
target_link_libraries(hotfire_proto PUBLIC protobuf::libprotobuf)
target_include_directories(hotfire_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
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

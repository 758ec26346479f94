# hotfire::proto: generated code for proto/hotfire/v1/*.proto. Linked by the formats library, the
# server and the clients; never by hotfire::core.
file(GLOB HOTFIRE_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hotfire/v1/*.proto)
add_library(hotfire_proto ${HOTFIRE_PROTOS})
add_library(hotfire::proto ALIAS hotfire_proto)
target_compile_features(hotfire_proto PUBLIC cxx_std_20)
target_link_libraries(hotfire_proto PUBLIC protobuf::libprotobuf)
target_include_directories(hotfire_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET hotfire_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
if(HOTFIRE_SANITIZE)
  target_compile_options(hotfire_proto PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(hotfire_proto PUBLIC -fsanitize=address,undefined)
endif()

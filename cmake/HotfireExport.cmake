# The CMake package an outside project uses to link the C++ client (docs/client.md):
#
#   find_package(Hotfire REQUIRED COMPONENTS client)
#   target_link_libraries(app PRIVATE Hotfire::client)
#
# Installed with `cmake --install build --prefix P --component client-dev`: the libraries
# hotfire::client needs and their public headers (the client's, the formats' and the engine's
# it includes, the protocol's, and the generated hotfire/v1/*.pb.h), the .proto files, and
# lib/cmake/Hotfire/{HotfireConfig,HotfireConfigVersion,HotfireTargets}.cmake. The exported
# targets are Hotfire::client and what it links: Hotfire::grpc_service, Hotfire::proto,
# Hotfire::protocol (the wire contract it shares with hotfired), Hotfire::formats, Hotfire::core. None of them links prometheus-cpp, civetweb, SQLite or the
# server: the client's dependencies are Abseil, Eigen (the engine's headers), protobuf and gRPC,
# which HotfireConfig.cmake finds again in the consumer (Debian's -dev packages).
#
# Also the C API (clients/capi/, docs/c-api.md): Hotfire::c, libhotfire_c.so.1 with its soname
# link and hotfire/hotfire_c.h (`find_package(Hotfire REQUIRED COMPONENTS c)`); a program that is
# not built with CMake links -lhotfire_c and needs nothing else at build time.
#
# Every install rule here names the component `client-dev`, so the .deb packaging
# (cmake/HotfirePackaging.cmake) can put the development files in a package of their own.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(HOTFIRE_CLIENT_EXPORTED_TARGETS hotfire_core hotfire_formats hotfire_proto hotfire_protocol hotfire_grpc_service hotfire_client hotfire_c)
foreach(target ${HOTFIRE_CLIENT_EXPORTED_TARGETS})
  string(REGEX REPLACE "^hotfire_" "" short ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${short})
endforeach()

install(TARGETS ${HOTFIRE_CLIENT_EXPORTED_TARGETS}
        EXPORT HotfireClientTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT client-dev
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT client-dev
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Public headers: each library's include/ folder as it is (they hold only public headers), and
# the generated messages and stubs (build/proto/hotfire/v1/*.pb.h).
foreach(dir core/include formats/include protocol/include clients/client/include clients/capi/include)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          COMPONENT client-dev FILES_MATCHING PATTERN "*.h")
endforeach()
install(DIRECTORY ${PROJECT_BINARY_DIR}/proto/hotfire/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/hotfire
        COMPONENT client-dev FILES_MATCHING PATTERN "*.pb.h")
# The protocol itself, for stubs in other languages (each file sets its go_package).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/proto/hotfire/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hotfire/proto/hotfire
        COMPONENT client-dev FILES_MATCHING PATTERN "*.proto")

set(HOTFIRE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Hotfire)
install(EXPORT HotfireClientTargets NAMESPACE Hotfire:: FILE HotfireClientTargets.cmake
        DESTINATION ${HOTFIRE_CMAKE_DIR} COMPONENT client-dev)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/HotfireConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/cmake/HotfireConfig.cmake
                              INSTALL_DESTINATION ${HOTFIRE_CMAKE_DIR})
# 0.x: a minor version may break the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cmake/HotfireConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cmake/HotfireConfig.cmake ${PROJECT_BINARY_DIR}/cmake/HotfireConfigVersion.cmake
              ${CMAKE_CURRENT_LIST_DIR}/HotfireHdf5.cmake
        DESTINATION ${HOTFIRE_CMAKE_DIR} COMPONENT client-dev)

# hotfire::dashboard and `hotfire-dashboard`: the live web dashboard (docs/dashboard.md). The
# library holds what is tested without a browser (SSE buffer and format, JSON, session merging,
# logins) and the civetweb server; the page is web/ (uPlot from npm: `npm ci` in web/).
hotfire_add_library(dashboard)
find_package(Threads REQUIRED)
target_link_libraries(hotfire_dashboard
  PUBLIC hotfire::client hotfire::proto absl::status absl::statusor absl::synchronization absl::time
  PRIVATE civetweb::civetweb OpenSSL::Crypto absl::strings absl::str_format Threads::Threads ${CMAKE_DL_LIBS})

# TLS with Debian's civetweb and OpenSSL 3 (openssl3_compat/libssl_compat.cc says why): a
# libssl.so whose soname civetweb's dlopen("libssl.so") finds already loaded. It is built into a
# folder of its own, as libssl.so, so that the dashboard's RUNPATH finds it before the system's.
add_library(hotfire_libssl_compat SHARED openssl3_compat/libssl_compat.cc)
hotfire_configure_target(hotfire_libssl_compat)
set_target_properties(hotfire_libssl_compat PROPERTIES
  OUTPUT_NAME ssl NO_SONAME ON CXX_VISIBILITY_PRESET hidden
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/openssl3_compat)
target_link_options(hotfire_libssl_compat PRIVATE -Wl,-soname,libssl.so -Wl,--no-as-needed)
target_link_libraries(hotfire_libssl_compat PRIVATE OpenSSL::SSL)

add_executable(hotfire-dashboard dashboard_main.cc)
hotfire_configure_target(hotfire-dashboard)
target_compile_definitions(hotfire-dashboard PRIVATE HOTFIRE_DASHBOARD_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web")
target_link_libraries(hotfire-dashboard PRIVATE hotfire::dashboard hotfire_libssl_compat absl::flags absl::flags_parse
                      absl::flags_usage absl::strings)
# Linked although no symbol of it is used directly: civetweb reaches it through dlopen.
target_link_options(hotfire-dashboard PRIVATE -Wl,--no-as-needed)

# The page's one dependency, uPlot, pinned by web/package-lock.json. scripts/install-deps.sh runs
# `npm ci`; this only says so when it has not been run.
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/web/node_modules/uplot/dist/uPlot.iife.min.js)
  message(WARNING "clients/dashboard/web/node_modules is missing: run `npm ci` there (scripts/install-deps.sh does)")
endif()

# hotfire::dashboard and `hotfire-dashboard`: the live web dashboard (docs/dashboard.md). The
# library holds what is tested without a browser (SSE buffer and format, JSON, session merging,
# logins) and the civetweb server; the page is web/ (uPlot from npm: `npm ci` in web/).
hotfire_add_library(dashboard)
find_package(Threads REQUIRED)
target_link_libraries(hotfire_dashboard
  PUBLIC hotfire::client hotfire::proto absl::status absl::statusor absl::synchronization absl::time
  PRIVATE civetweb::civetweb OpenSSL::Crypto absl::strings absl::str_format Threads::Threads ${CMAKE_DL_LIBS})

add_executable(hotfire-dashboard dashboard_main.cc)
hotfire_configure_target(hotfire-dashboard)
target_compile_definitions(hotfire-dashboard PRIVATE HOTFIRE_DASHBOARD_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web")
target_link_libraries(hotfire-dashboard PRIVATE hotfire::dashboard absl::flags absl::flags_parse absl::flags_usage
                      absl::strings)

# The page's one dependency, uPlot, pinned by web/package-lock.json. scripts/install-deps.sh runs
# `npm ci`; this only says so when it has not been run.
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/web/node_modules/uplot/dist/uPlot.iife.min.js)
  message(WARNING "clients/dashboard/web/node_modules is missing: run `npm ci` there (scripts/install-deps.sh does)")
endif()

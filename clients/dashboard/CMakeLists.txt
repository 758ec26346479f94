# hotfire::dashboard and `hotfire-dashboard`: the live web dashboard (docs/dashboard.md). The
# library holds what is tested without a browser (SSE buffer and format, JSON, session merging,
# logins) and the civetweb server; the page is web/ (uPlot from npm: `npm ci` in web/).
hotfire_add_library(dashboard)
find_package(Threads REQUIRED)
target_link_libraries(hotfire_dashboard
  PUBLIC hotfire::client hotfire::formats hotfire::proto absl::status absl::statusor absl::synchronization absl::time
  PRIVATE civetweb::civetweb OpenSSL::Crypto absl::strings absl::str_format Threads::Threads ${CMAKE_DL_LIBS})

add_executable(hotfire-dashboard dashboard_main.cc)
hotfire_configure_target(hotfire-dashboard)
# The default --web_root of a dashboard that finds no installed page beside it: an installed program
# (<prefix>/bin) uses <prefix>/share/hotfire/dashboard, where the install below puts the page,
# whatever the prefix (hotfire/dashboard/web_root.h); one run from the build tree uses this folder.
set(HOTFIRE_DASHBOARD_WEB_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/web" CACHE PATH
    "hotfire-dashboard's --web_root when no page is installed beside the program (the build tree's)")
target_compile_definitions(hotfire-dashboard PRIVATE HOTFIRE_DASHBOARD_WEB_DIR="${HOTFIRE_DASHBOARD_WEB_ROOT}")
# HTTP only: TLS is terminated by nginx in front (deploy/nginx/dashboard.conf, docs/dashboard.md
# says why the in-process HTTPS of Debian 12's civetweb was dropped).
target_link_libraries(hotfire-dashboard PRIVATE hotfire::dashboard hotfire::cmdline absl::flags absl::strings)

# The page's one dependency, uPlot, pinned by web/package-lock.json. scripts/install-deps.sh runs
# `npm ci`; this only says so when it has not been run.
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/web/node_modules/uplot/dist/uPlot.iife.min.js)
  message(WARNING "clients/dashboard/web/node_modules is missing: run `npm ci` there (scripts/install-deps.sh does)")
endif()

# Installed (cmake --install; the hotfire-dashboard Debian package, cmake/HotfirePackaging.cmake): the program in <prefix>/bin,
# and the page with uPlot's dist folder (and its licence) in <prefix>/share/hotfire/dashboard, laid
# out as web/ is so that the default --uplot_dist (<web_root>/node_modules/uplot/dist) holds there too.
install(TARGETS hotfire-dashboard RUNTIME DESTINATION bin COMPONENT hotfire-dashboard)
install(FILES web/index.html web/app.js web/style.css DESTINATION share/hotfire/dashboard COMPONENT hotfire-dashboard)
install(DIRECTORY web/node_modules/uplot/dist DESTINATION share/hotfire/dashboard/node_modules/uplot
        COMPONENT hotfire-dashboard)
install(FILES web/node_modules/uplot/LICENSE web/node_modules/uplot/package.json
        DESTINATION share/hotfire/dashboard/node_modules/uplot COMPONENT hotfire-dashboard)

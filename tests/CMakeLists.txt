include(GoogleTest)

# One GoogleTest executable per *_test.cc file in DIR, linked against LIBS.
function(hotfire_add_tests dir)
  file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  foreach(source ${test_sources})
    get_filename_component(name ${source} NAME_WE)
    set(target ${dir}_${name})
    add_executable(${target} ${source})
    hotfire_configure_target(${target})
    target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest GTest::gmock GTest::gtest_main)
    target_compile_definitions(${target} PRIVATE HOTFIRE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # support/
    if(dir STREQUAL "cli")  # end-to-end tests run the real `hotfire` program
      target_compile_definitions(${target} PRIVATE HOTFIRE_CLI_PATH="$<TARGET_FILE:hotfire>")
      add_dependencies(${target} hotfire)
    endif()
    if(dir STREQUAL "cli" OR dir STREQUAL "client")  # replay and streamer tests start hotfired
      target_compile_definitions(${target} PRIVATE HOTFIRE_HOTFIRED_PATH="$<TARGET_FILE:hotfired>")
      add_dependencies(${target} hotfired)
    endif()
    if(dir STREQUAL "service")  # the process tests run the real hotfired and its health probe
      target_compile_definitions(${target} PRIVATE HOTFIRE_HOTFIRED_PATH="$<TARGET_FILE:hotfired>"
                                 HOTFIRE_HEALTH_PROBE_PATH="$<TARGET_FILE:hotfire-health-probe>")
      add_dependencies(${target} hotfired hotfire-health-probe)
      if(name STREQUAL "hotfired_process_test")  # a client of grpc.health.v1 and reflection
        target_link_libraries(${target} PRIVATE hotfire::grpc_std)
      endif()
    endif()
    # Tiers (scripts/test.sh): "e2e" tests start real processes (hotfired, the CLI, Prometheus) and
    # run once; "unit" tests run in process and run again under the sanitizers. Test names start
    # with the folder, like the Python ones ("journal.RecordCodecTest.X"), so `ctest -R journal`
    # selects a folder; a label cannot carry it (gtest_discover_tests splits a list of labels).
    set(tier unit)
    if(dir STREQUAL "cli" OR name MATCHES "^(streamer_test|resume_scenarios_test|hotfired_process_test|prometheus_test)$")
      set(tier e2e)
    endif()
    gtest_discover_tests(${target} TEST_PREFIX "${dir}." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900
                         LABELS ${tier})
  endforeach()
endfunction()

hotfire_add_tests(core hotfire::core)
hotfire_add_tests(sim hotfire::sim hotfire::core)
hotfire_add_tests(eval hotfire::eval hotfire::core)
hotfire_add_tests(tune hotfire::tune hotfire::core)
hotfire_add_tests(formats hotfire::formats hotfire::core hotfire::proto)
hotfire_add_tests(server hotfire::server hotfire::formats hotfire::core hotfire::proto)
hotfire_add_tests(service hotfire::service hotfire::server hotfire::client hotfire::formats hotfire::core hotfire::proto)
hotfire_add_tests(client hotfire::client hotfire::formats hotfire::core hotfire::grpc_service)
hotfire_add_tests(cli hotfire::formats hotfire::core hotfire::eval)
target_link_libraries(cli_jepsen_test PRIVATE hotfire::client)  # the operator acknowledging alarms
hotfire_add_tests(dashboard hotfire::dashboard hotfire::proto)
hotfire_add_tests(journal hotfire::journal absl::strings absl::str_format)
# SQLite::SQLite3: the tests check the alarm_events table with plain SQL, as people will.
hotfire_add_tests(archive hotfire::archive hotfire::proto SQLite::SQLite3 absl::strings)

# The Python tools (figures, reports) under Debian's /usr/bin/python3, which has numpy and
# matplotlib. Each tests/python/test_*.py is one ctest test.
file(GLOB HOTFIRE_PYTHON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
foreach(test_file ${HOTFIRE_PYTHON_TESTS})
  get_filename_component(name ${test_file} NAME_WE)
  add_test(NAME python.${name}
           COMMAND /usr/bin/python3 -m unittest -v ${name}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.${name} PROPERTIES TIMEOUT 600 LABELS e2e
                       ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_CLI_PATH=$<TARGET_FILE:hotfire>")
endforeach()

# Metrics: in-process tests of hotfire::metrics, and the end-to-end test against a real
# Prometheus server (/usr/bin/prometheus) scraping the real hotfired while `hotfire replay` runs.
hotfire_add_tests(metrics hotfire::metrics hotfire::server hotfire::formats hotfire::core hotfire::proto)
foreach(target metrics_prometheus_test)
  target_compile_definitions(${target} PRIVATE HOTFIRE_HOTFIRED_PATH="$<TARGET_FILE:hotfired>"
                             HOTFIRE_CLI_PATH="$<TARGET_FILE:hotfire>")
  add_dependencies(${target} hotfired hotfire)
endforeach()
# The deploy's Prometheus files: configuration and rules parse, and the rules' unit tests pass.
add_test(NAME metrics.promtool
         COMMAND /bin/sh -c "promtool check config prometheus.yml && promtool check rules hotfire_rules.yml && promtool test rules hotfire_rules_test.yaml"
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/deploy/prometheus)
set_tests_properties(metrics.promtool PROPERTIES TIMEOUT 120 LABELS e2e)

# The Python client (clients/python) against a real hotfired, under Debian's /usr/bin/python3
# (python3-grpcio, python3-protobuf, numpy, pandas). Each tests/python_client/test_*.py is one
# ctest test; the stubs come from the hotfire_python_stubs target.
if(TARGET hotfire_python_stubs)
  file(GLOB HOTFIRE_PYTHON_CLIENT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python_client/test_*.py)
  foreach(test_file ${HOTFIRE_PYTHON_CLIENT_TESTS})
    get_filename_component(name ${test_file} NAME_WE)
    add_test(NAME python_client.${name}
             COMMAND /usr/bin/python3 -m unittest -v ${name}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python_client)
    set_tests_properties(python_client.${name} PROPERTIES TIMEOUT 900 LABELS e2e
      ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_CLI_PATH=$<TARGET_FILE:hotfire>;HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;HOTFIRE_PYTHON_STUBS=${HOTFIRE_PYTHON_STUBS_DIR};PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()

# The dashboard in a real browser (tests/dashboard/dashboard_e2e.mjs): real hotfired, the
# dashboard and Debian's chromium driven by playwright-core (`npm ci` in tests/dashboard, which
# scripts/install-deps.sh runs). Screenshots land in tests/dashboard-artifacts/ of the build.
find_program(HOTFIRE_NODE node)
if(HOTFIRE_NODE)
  add_test(NAME dashboard.browser_e2e
           COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_e2e.mjs ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/dashboard-artifacts $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire>
                   $<TARGET_FILE:hotfire-dashboard>)
  set_tests_properties(dashboard.browser_e2e PROPERTIES TIMEOUT 400 LABELS e2e)
  # HTTPS with a certificate made by openssl, through a real TLS client (Node's https).
  add_test(NAME dashboard.tls
           COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_tls.mjs ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire-dashboard>)
  set_tests_properties(dashboard.tls PROPERTIES TIMEOUT 120 LABELS e2e)
  # Two real hotfired behind one dashboard: every run listed on its instance, one dying.
  add_test(NAME dashboard.multi_instance
           COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_multi.mjs ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire> $<TARGET_FILE:hotfire-dashboard>)
  set_tests_properties(dashboard.multi_instance PROPERTIES TIMEOUT 300 LABELS e2e)
  # A run hotfired archived and forgot (--data_dir, --closed_retention=1s), listed and read in
  # the browser with "archive" ticked; an instance without an archive named as having none.
  add_test(NAME dashboard.archive
           COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_archive.mjs ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/dashboard-artifacts $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire>
                   $<TARGET_FILE:hotfire-dashboard>)
  set_tests_properties(dashboard.archive PROPERTIES TIMEOUT 300 LABELS e2e)
else()
  message(WARNING "node not found: the dashboard's browser test is not registered (scripts/install-deps.sh)")
endif()

# The deployment files (tests/deploy/test_*.py under Debian's /usr/bin/python3 with python3-yaml):
# yamllint, the manifests' consistency, and their hotfired flag file started for real.
file(GLOB HOTFIRE_DEPLOY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/deploy/test_*.py)
foreach(test_file ${HOTFIRE_DEPLOY_TESTS})
  get_filename_component(name ${test_file} NAME_WE)
  add_test(NAME deploy.${name}
           COMMAND /usr/bin/python3 -m unittest -v ${name}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/deploy)
  set_tests_properties(deploy.${name} PROPERTIES TIMEOUT 300 LABELS e2e
    ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;HOTFIRE_DASHBOARD_PATH=$<TARGET_FILE:hotfire-dashboard>;HOTFIRE_HEALTH_PROBE_PATH=$<TARGET_FILE:hotfire-health-probe>;PYTHONDONTWRITEBYTECODE=1")
endforeach()

# Scaling past one machine (tests/scaling/test_nginx_scaling.py): three real hotfired behind
# Debian's nginx with deploy/nginx/'s configuration, thirty concurrent replays of 100 s each
# through it, an instance killed mid-run and returned. About four minutes.
if(TARGET hotfire_python_stubs AND EXISTS /usr/sbin/nginx)
  add_test(NAME scaling.nginx
           COMMAND /usr/bin/python3 -m unittest -v test_nginx_scaling
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scaling)
  set_tests_properties(scaling.nginx PROPERTIES TIMEOUT 1200 LABELS e2e
    ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_CLI_PATH=$<TARGET_FILE:hotfire>;HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;HOTFIRE_PYTHON_STUBS=${HOTFIRE_PYTHON_STUBS_DIR};PYTHONDONTWRITEBYTECODE=1")
elseif(NOT EXISTS /usr/sbin/nginx)
  message(WARNING "nginx not found: the scaling test is not registered (scripts/install-deps.sh)")
endif()

# The Debian packages (tests/packaging/test_packages.py): cpack from this build tree into a
# temporary folder, the packages inspected with dpkg-deb, their units with systemd-analyze verify,
# their programs extracted and run on loopback; `cmake --install` into a temporary prefix.
add_test(NAME packaging.debian_packages
         COMMAND /usr/bin/python3 -m unittest -v test_packages
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/packaging)
set_tests_properties(packaging.debian_packages PROPERTIES TIMEOUT 600 LABELS e2e
  ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_BUILD_DIR=${PROJECT_BINARY_DIR};HOTFIRE_CPACK=${CMAKE_CPACK_COMMAND};HOTFIRE_CMAKE=${CMAKE_COMMAND};PYTHONDONTWRITEBYTECODE=1")

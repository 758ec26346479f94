include(GoogleTest)

# Every "unit" test executable (the sanitizer pass of scripts/test.sh builds just these, not the
# programs and end-to-end tests that run only once).
add_custom_target(hotfire_unit_tests)

# One GoogleTest executable per *_test.cc file in DIR, linked against LIBS.
function(hotfire_add_tests dir)
  file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  foreach(source ${test_sources})
    get_filename_component(name ${source} NAME_WE)
    set(target ${dir}_${name})
    add_executable(${target} ${source})
    hotfire_configure_test(${target})
    target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest GTest::gmock GTest::gtest_main)
    target_compile_definitions(${target} PRIVATE HOTFIRE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # support/
    if(dir STREQUAL "cli")  # end-to-end tests run the real `hotfire` program
      target_compile_definitions(${target} PRIVATE HOTFIRE_CLI_PATH="$<TARGET_FILE:hotfire>")
      add_dependencies(${target} hotfire)
    endif()
    if(dir STREQUAL "cli" OR dir STREQUAL "client" OR dir STREQUAL "package")  # these start hotfired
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
      if(name STREQUAL "daemon_command_line_test")  # the three programs' help, version and typos
        target_compile_definitions(${target} PRIVATE HOTFIRE_DASHBOARD_PATH="$<TARGET_FILE:hotfire-dashboard>")
        add_dependencies(${target} hotfire-dashboard)
        target_link_libraries(${target} PRIVATE hotfire::version)
      endif()
    endif()
    # Tiers (scripts/test.sh): "e2e" tests start real processes (hotfired, the CLI, Prometheus) and
    # run once; "unit" tests run in process and run again under the sanitizers. Test names start
    # with the folder, like the Python ones ("journal.RecordCodecTest.X"), so `ctest -R journal`
    # selects a folder; a label cannot carry it (gtest_discover_tests splits a list of labels).
    set(tier unit)
    if(dir STREQUAL "cli" OR dir STREQUAL "package" OR name MATCHES "^(streamer_test|resume_scenarios_test|hotfired_process_test|daemon_command_line_test|prometheus_test|csv_to_hdf5_test)$")
      set(tier e2e)
    endif()
    if(dir STREQUAL "cli" AND name MATCHES "^(suggest_test|parsed_input_test)$")  # in process
      set(tier unit)
    endif()
    if(tier STREQUAL "unit")
      add_dependencies(hotfire_unit_tests ${target})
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
target_link_libraries(formats_recording_hdf5_test PRIVATE "$<LINK_LIBRARY:HOTFIRE_AS_NEEDED,hotfire::hdf5>")  # writes its files
hotfire_add_tests(cmdline hotfire::cmdline hotfire::suggest absl::flags absl::flags_reflection)
hotfire_add_tests(protocol hotfire::protocol hotfire::formats)
hotfire_add_tests(auth hotfire::auth)
hotfire_add_tests(server hotfire::server hotfire::formats hotfire::core hotfire::proto)
hotfire_add_tests(service hotfire::service hotfire::server hotfire::client hotfire::formats hotfire::core hotfire::proto)
# Clang's -Wthread-safety over the server's sources (syntax only: about a minute on 2 cores), for a
# GCC tree. A clang tree needs no such test: it compiles every target with -Wthread-safety -Werror
# (cmake/HotfireTarget.cmake), and scripts/test.sh's sanitizer tree is a clang tree, so the test
# command turns this one off in its GCC tree rather than run the analysis twice.
option(HOTFIRE_THREAD_SAFETY_TEST "Register the test server.thread_safety (clang's analysis over server/) in a GCC build" ON)
if(HOTFIRE_THREAD_SAFETY_TEST AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_test(NAME server.thread_safety COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-thread-safety.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(server.thread_safety PROPERTIES TIMEOUT 900 LABELS unit)
endif()
hotfire_add_tests(client hotfire::client hotfire::formats hotfire::core hotfire::grpc_service)
hotfire_add_tests(cli hotfire::formats hotfire::core hotfire::eval)
target_link_libraries(cli_jepsen_test PRIVATE hotfire::client)  # the operator acknowledging alarms
target_link_libraries(cli_keep_run_test PRIVATE hotfire::client)  # the operator, and the second server's record
# The command line's "did you mean", compiled in from the tool's folder (the tool is one program).
target_sources(cli_suggest_test PRIVATE ${PROJECT_SOURCE_DIR}/clients/cli/suggest.cc)
target_link_libraries(cli_suggest_test PRIVATE hotfire::suggest)
target_include_directories(cli_suggest_test PRIVATE ${PROJECT_SOURCE_DIR}/clients/cli)
# `hotfire stream`'s batching of stdin, compiled in from the tool's folder as the suggestion is.
target_sources(cli_parsed_input_test PRIVATE ${PROJECT_SOURCE_DIR}/clients/cli/parsed_input.cc)
target_link_libraries(cli_parsed_input_test PRIVATE hotfire::client)
target_include_directories(cli_parsed_input_test PRIVATE ${PROJECT_SOURCE_DIR}/clients/cli)
hotfire_add_tests(dashboard hotfire::dashboard hotfire::proto)
# The exported client package (cmake/HotfireExport.cmake): installs this build's client-dev
# component into a temporary prefix, builds examples/client_consumer against it, runs it against
# hotfired and compares its outputs with `hotfire detect`'s (e2e: about a minute, most of it the
# consumer's compile). Built after the libraries it installs.
hotfire_add_tests(package hotfire::formats hotfire::core hotfire::proto)
target_compile_definitions(package_client_package_test PRIVATE
  HOTFIRE_CLI_PATH="$<TARGET_FILE:hotfire>" HOTFIRE_BINARY_DIR="${PROJECT_BINARY_DIR}"
  HOTFIRE_CMAKE_COMMAND="${CMAKE_COMMAND}" HOTFIRE_CMAKE_GENERATOR="${CMAKE_GENERATOR}"
  HOTFIRE_CXX_COMPILER="${CMAKE_CXX_COMPILER}" HOTFIRE_CXX_COMPILER_LAUNCHER="${CMAKE_CXX_COMPILER_LAUNCHER}")
add_dependencies(package_client_package_test hotfire hotfire_client hotfire_grpc_service)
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

# The Python client (clients/python) as a bench host uses it: its wheel (hotfire_python_wheel)
# installed into a fresh virtual environment with Debian's site packages (python3-grpcio,
# python3-protobuf, numpy, pandas), no PYTHONPATH. python_client.install_wheel makes the venv (the
# fixture the others require, so `ctest -R python_client.test_tls` makes it too); each
# tests/python_client/test_*.py is then one ctest test run by the venv's interpreter, against a
# real hotfired; python_client.mypy type-checks the installed package and a caller of it.
if(TARGET hotfire_python_wheel)
  set(HOTFIRE_PYTHON_VENV ${CMAKE_CURRENT_BINARY_DIR}/python-venv)
  add_test(NAME python_client.install_wheel
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python_client/install_wheel.sh ${HOTFIRE_SYSTEM_PYTHON}
                   ${HOTFIRE_PYTHON_VENV} ${HOTFIRE_PYTHON_WHEEL})
  set_tests_properties(python_client.install_wheel PROPERTIES TIMEOUT 300 LABELS e2e
                       FIXTURES_SETUP hotfire_python_venv)
  set(HOTFIRE_PYTHON_CLIENT_ENV "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_CLI_PATH=$<TARGET_FILE:hotfire>;HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;HOTFIRE_PYTHON_WHEEL=${HOTFIRE_PYTHON_WHEEL};HOTFIRE_PROJECT_VERSION=${PROJECT_VERSION};PYTHONDONTWRITEBYTECODE=1")
  # Through env: the venv's interpreter exists only once the fixture has run, and ctest looks a
  # test's executable up when it lists the tests.
  set(HOTFIRE_VENV_PYTHON /usr/bin/env ${HOTFIRE_PYTHON_VENV}/bin/python)
  file(GLOB HOTFIRE_PYTHON_CLIENT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python_client/test_*.py)
  foreach(test_file ${HOTFIRE_PYTHON_CLIENT_TESTS})
    get_filename_component(name ${test_file} NAME_WE)
    add_test(NAME python_client.${name}
             COMMAND ${HOTFIRE_VENV_PYTHON} -m unittest -v ${name}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python_client)
    set_tests_properties(python_client.${name} PROPERTIES TIMEOUT 900 LABELS e2e
      FIXTURES_REQUIRED hotfire_python_venv ENVIRONMENT "${HOTFIRE_PYTHON_CLIENT_ENV}")
  endforeach()
  find_program(HOTFIRE_MYPY mypy)  # Debian's mypy, optional
  if(HOTFIRE_MYPY)
    add_test(NAME python_client.mypy
             COMMAND ${HOTFIRE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_client/type_check.py
                     ${HOTFIRE_MYPY} ${HOTFIRE_PYTHON_VENV}/bin/python ${PROJECT_SOURCE_DIR}/clients/python/pyproject.toml
                     ${HOTFIRE_PYTHON_PACKAGE_DIR})
    set_tests_properties(python_client.mypy PROPERTIES TIMEOUT 300 LABELS e2e
                         FIXTURES_REQUIRED hotfire_python_venv)
  endif()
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
  # The control room's screen on a run of another circuit during a fault: grouped alarms, the
  # counts, meanings, limit lines and evidence words, nothing clipped at 1366/1600/1920 px.
  add_test(NAME dashboard.screens
           COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_screens.mjs ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/dashboard-artifacts $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire>
                   $<TARGET_FILE:hotfire-dashboard>)
  set_tests_properties(dashboard.screens PROPERTIES TIMEOUT 180 LABELS e2e)
  # HTTPS with a certificate made by openssl, through a real TLS client (Node's https).
  # HTTPS as deployed: nginx with deploy/nginx/dashboard.conf in front of the dashboard.
  if(EXISTS /usr/sbin/nginx)
    add_test(NAME dashboard.tls
             COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_tls.mjs ${PROJECT_SOURCE_DIR}
                     $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire> $<TARGET_FILE:hotfire-dashboard>)
    set_tests_properties(dashboard.tls PROPERTIES TIMEOUT 120 LABELS e2e)
  else()
    message(WARNING "nginx not found: the dashboard's HTTPS test is not registered (scripts/install-deps.sh)")
  endif()
  # Idle, slow-loris and SSE-hogging clients from other loopback addresses while chromium loads
  # the page and follows a live run (tests/dashboard/dashboard_slowloris.mjs).
  add_test(NAME dashboard.slowloris
           COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_slowloris.mjs ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire> $<TARGET_FILE:hotfire-dashboard>)
  set_tests_properties(dashboard.slowloris PROPERTIES TIMEOUT 300 LABELS e2e)
  # Two real hotfired behind one dashboard: every run listed on its instance, one dying.
  add_test(NAME dashboard.multi_instance
           COMMAND ${HOTFIRE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_multi.mjs ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:hotfired> $<TARGET_FILE:hotfire> $<TARGET_FILE:hotfire-dashboard>)
  set_tests_properties(dashboard.multi_instance PROPERTIES TIMEOUT 300 LABELS e2e)
  # A run hotfired archived and forgot (--data_dir, --closed_retention_s=1), listed and read in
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
    ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;HOTFIRE_DASHBOARD_PATH=$<TARGET_FILE:hotfire-dashboard>;HOTFIRE_HEALTH_PROBE_PATH=$<TARGET_FILE:hotfire-health-probe>;PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}/support;PYTHONDONTWRITEBYTECODE=1")
endforeach()

# Scaling past one machine (tests/scaling/test_nginx_scaling.py): three real hotfired behind
# Debian's nginx with deploy/nginx/'s configuration, thirty concurrent replays of 100 s each
# through it, an instance killed mid-run and returned. About two and a half minutes, mostly waiting
# on the runs' pace: COST makes ctest start it first (a fresh tree has no timing history), so the
# other tests run beside it instead of the whole pass waiting for it at the end.
if(TARGET hotfire_python_wheel AND EXISTS /usr/sbin/nginx)
  add_test(NAME scaling.nginx  # the Python client from the wheel's venv (python_client.install_wheel)
           COMMAND ${HOTFIRE_VENV_PYTHON} -m unittest -v test_nginx_scaling
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scaling)
  set_tests_properties(scaling.nginx PROPERTIES TIMEOUT 1200 COST 1000 LABELS e2e FIXTURES_REQUIRED hotfire_python_venv
    ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_CLI_PATH=$<TARGET_FILE:hotfire>;HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;PYTHONDONTWRITEBYTECODE=1")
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
  ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_BUILD_DIR=${PROJECT_BINARY_DIR};HOTFIRE_CPACK=${CMAKE_CPACK_COMMAND};HOTFIRE_CMAKE=${CMAKE_COMMAND};PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}/support;PYTHONDONTWRITEBYTECODE=1")

# The C API (clients/capi/, docs/c-api.md): a C99 program and Python's ctypes stream the
# reference run through libhotfire_c.so.1 to a real hotfired and get detect's outputs (e2e).
enable_language(C)
add_executable(capi_stream_recording capi/stream_recording.c)
set_target_properties(capi_stream_recording PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(capi_stream_recording PRIVATE -Wall -Wextra -Werror -pedantic)
target_link_libraries(capi_stream_recording PRIVATE hotfire::c)
add_test(NAME capi.test_c_api COMMAND /usr/bin/python3 -m unittest -v test_c_api
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/capi)
set_tests_properties(capi.test_c_api PROPERTIES TIMEOUT 600 LABELS e2e
  ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_CLI_PATH=$<TARGET_FILE:hotfire>;HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;HOTFIRE_C_LIBRARY=$<TARGET_FILE:hotfire_c>;HOTFIRE_CAPI_PROGRAM=$<TARGET_FILE:capi_stream_recording>;PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}/python_client:${CMAKE_CURRENT_SOURCE_DIR}/support;PYTHONDONTWRITEBYTECODE=1")

# `hotfire stream` fed through a pipe as a DAQ program would (tests/cli/test_stream.py, e2e):
# alarms while the pipe is open, detect's files byte for byte, a malformed line, a header-only
# stdin, SIGINT.
add_test(NAME cli.test_stream COMMAND /usr/bin/python3 -m unittest -v test_stream
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
set_tests_properties(cli.test_stream PROPERTIES TIMEOUT 600 LABELS e2e
  ENVIRONMENT "HOTFIRE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HOTFIRE_CLI_PATH=$<TARGET_FILE:hotfire>;HOTFIRE_HOTFIRED_PATH=$<TARGET_FILE:hotfired>;PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}/python_client:${CMAKE_CURRENT_SOURCE_DIR}/support;PYTHONDONTWRITEBYTECODE=1")

# Target-scoped settings shared by every Hotfire target. Nothing here touches global flags.
#
# Results must not depend on the machine, so no -ffast-math and no -march=native: the engine's
# outputs are compared bit for bit between the offline tool, the service and other machines.

function(hotfire_configure_target target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror)
  if(NOT HOTFIRE_FULL_DEBUG_INFO)
    # Line tables (-g1) rather than the build type's full -g: backtraces, perf and sanitizer reports
    # still name file and line, and a cold build compiles about 30 % faster (tests/server/
    # session_test.cc: 23.7 s -> 16.3 s with GCC 12 on the 2-core CI machine; docs/performance.md).
    # -DHOTFIRE_FULL_DEBUG_INFO=ON for a debugger's view of locals.
    target_compile_options(${target} PRIVATE $<$<CONFIG:RelWithDebInfo>:-g1>)
  endif()
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    # Clang checks the ABSL_GUARDED_BY / ABSL_EXCLUSIVE_LOCKS_REQUIRED annotations as it compiles
    # (-Werror above makes a violation a build error): the sanitizer tree of scripts/test.sh is
    # this clang build. A GCC tree runs the same analysis as the test server.thread_safety.
    target_compile_options(${target} PRIVATE -Wthread-safety)
  endif()
  if(HOTFIRE_SANITIZE)
    # -O1 -g1 after the build type's -O2 -g (the last one wins): the sanitizer tree compiles about
    # 40 % faster (server/src/session.cc: 22.8 s -> 13.2 s on the 2-core CI machine) and line
    # tables are all an ASan/UBSan report needs. The sanitizers catch the same errors at -O1.
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined
                                             -fno-omit-frame-pointer -O1 -g1)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
endfunction()

# hotfire_configure_test(<target>): a test executable. Its own code (assertions, naive references,
# fixtures) is compiled at -Og: the code under test is in the libraries, at the build type's
# optimisation. A GoogleTest file spends most of its compile in optimising gtest's and gmock's
# expansions (session_test.cc: 16.3 s at -O2 -g1, 10.9 s at -Og -g1). Floating-point results do not
# depend on the level: strict ISO C++ (no contraction into FMA), SSE2, no -ffast-math.
function(hotfire_configure_test target)
  hotfire_configure_target(${target})
  target_compile_options(${target} PRIVATE -Og)
endfunction()

# hotfire_add_library(<name>): the library hotfire_<name>, alias hotfire::<name>, from the
# current folder's src/*.cc with public headers in include/. Sources are globbed (with
# CONFIGURE_DEPENDS, so a new file re-runs CMake): one concept per file makes listing them by
# hand busywork. Dependencies are linked by the caller, target-scoped. The include folder is a
# BUILD_INTERFACE path so that an exported target (cmake/HotfireExport.cmake) carries the install
# prefix's include/ instead.
function(hotfire_add_library name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
  add_library(hotfire_${name} ${sources})
  add_library(hotfire::${name} ALIAS hotfire_${name})
  hotfire_configure_target(hotfire_${name})
  target_include_directories(hotfire_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
endfunction()

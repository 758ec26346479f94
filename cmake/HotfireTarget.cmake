# Target-scoped settings shared by every Hotfire target. Nothing here touches global flags.
#
# Results must not depend on the machine, so no -ffast-math and no -march=native: the engine's
# outputs are compared bit for bit between the offline tool, the service and other machines.

function(hotfire_configure_target target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror)
  if(HOTFIRE_SANITIZE)
    # -O1 -g1 after the build type's -O2 -g (the last one wins): the sanitizer tree compiles about
    # 40 % faster (server/src/session.cc: 22.8 s -> 13.2 s on the 2-core CI machine) and line
    # tables are all an ASan/UBSan report needs. The sanitizers catch the same errors at -O1.
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined
                                             -fno-omit-frame-pointer -O1 -g1)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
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

# hotfire::version: the version and build every program prints for --version (hotfire/version.h).
# The source is configured here so that a new commit rewrites one small file, not a header that
# every translation unit includes.
find_package(Git QUIET)
set(HOTFIRE_GIT_DESCRIBE unknown)
if(GIT_FOUND AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --abbrev=12
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE HOTFIRE_GIT_DESCRIBE
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT HOTFIRE_GIT_DESCRIBE)
    set(HOTFIRE_GIT_DESCRIBE unknown)
  endif()
endif()
set(HOTFIRE_BUILD_TYPE "${CMAKE_BUILD_TYPE}")
if(HOTFIRE_SANITIZE)
  string(APPEND HOTFIRE_BUILD_TYPE " ASan+UBSan")
endif()
configure_file(src/version.cc.in ${CMAKE_CURRENT_BINARY_DIR}/version.cc @ONLY)
add_library(hotfire_version ${CMAKE_CURRENT_BINARY_DIR}/version.cc)
add_library(hotfire::version ALIAS hotfire_version)
hotfire_configure_target(hotfire_version)
target_include_directories(hotfire_version PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)

cmake_minimum_required(VERSION 3.25)
project(hotfire VERSION 0.1.0 DESCRIPTION "Model-based fault detection for rocket-engine test benches" LANGUAGES CXX)

option(HOTFIRE_SANITIZE "Build every project target with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HOTFIRE_BUILD_TESTS "Build the unit and integration tests" ON)
option(HOTFIRE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(HOTFIRE_FUZZ "libFuzzer targets (clang)" OFF)
option(HOTFIRE_FULL_DEBUG_INFO "Full debug information (-g) in RelWithDebInfo builds instead of line tables (-g1)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# compile_commands.json, for clang's thread-safety analysis (scripts/check-thread-safety.sh).
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(HotfireTarget)

find_package(absl REQUIRED CONFIG)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Protobuf 3.21 REQUIRED)
find_package(gRPC 1.51 REQUIRED CONFIG)
find_package(OpenSSL REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(civetweb 1.15 REQUIRED CONFIG)  # the dashboard's HTTP server (libcivetweb-dev)
# The run archive's database (libsqlite3-dev). Here, not in server/archive/, so that the archive's
# tests, which read the database with the C API, see the imported target too.
find_package(SQLite3 REQUIRED)
# HDF5 recordings (libhdf5-dev; formats/include/hotfire/formats/recording_hdf5.h): hotfire::hdf5.
# Required: it is in Debian 12, and one build that reads every recording format is simpler than
# two. Here, like SQLite, so that the formats' tests, which write HDF5 files, see it too.
include(HotfireHdf5)

add_subdirectory(version)
add_subdirectory(cmdline)
add_subdirectory(proto)
add_subdirectory(protocol)  # the wire contract both sides link
add_subdirectory(auth)      # token hashing (tenants files)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(eval)
add_subdirectory(tune)
add_subdirectory(formats)
add_subdirectory(server)
add_subdirectory(clients)
include(HotfireExport)  # find_package(Hotfire COMPONENTS client) for outside projects

# Install rules of what is not a target, and the Debian packages (docs/install.md).
include(HotfirePackaging)

if(HOTFIRE_BUILD_TESTS)
  find_package(GTest 1.12 REQUIRED CONFIG)
  enable_testing()
  add_subdirectory(tests)
endif()

if(HOTFIRE_BUILD_BENCHMARKS)
  find_package(benchmark 1.7 REQUIRED CONFIG)
  add_subdirectory(bench)
endif()

if(HOTFIRE_FUZZ)  # fuzz/CMakeLists.txt: needs CMAKE_CXX_COMPILER=clang++-14
  add_subdirectory(fuzz)
endif()

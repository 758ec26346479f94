# libFuzzer targets: cmake -DHOTFIRE_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++-14 in a build folder of
# their own (docs/fuzzing.md). Each target is instrumented with AddressSanitizer and
# UndefinedBehaviorSanitizer, and so is the library it exercises: libFuzzer is guided by the
# coverage of the code under test, not of the harness. The generated protobuf code and the system
# libraries (protobuf, Abseil) are not instrumented: they are not what is under test.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "HOTFIRE_FUZZ needs clang (libFuzzer), e.g. -DCMAKE_CXX_COMPILER=clang++-14; "
                      "this build uses ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER}")
endif()

set(HOTFIRE_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# The libraries under test get coverage instrumentation without libFuzzer's main.
foreach(library hotfire_journal hotfire_formats hotfire_core)
  target_compile_options(${library} PRIVATE -fsanitize=fuzzer-no-link ${HOTFIRE_FUZZ_SANITIZERS})
  target_link_options(${library} INTERFACE -fsanitize=address,undefined)
endforeach()
# The engine is Eigen templates: under the sanitizers at -O2 it was 45 % of this tree's cold
# compile (multivariate_residual.cc alone 120 s on the shared 2-core machine, docs/fuzzing.md).
# -O1 with line tables (what OSS-Fuzz builds with) is enough for the reports and for coverage.
target_compile_options(hotfire_core PRIVATE -O1 -gline-tables-only)

# The tenants file loader alone (server/src/tenants.cc), instrumented like the libraries above,
# so that its fuzzer does not compile and link the whole of hotfire::server (sessions, journal,
# archive, SQLite) for one parser.
add_library(hotfire_fuzz_tenants OBJECT ${PROJECT_SOURCE_DIR}/server/src/tenants.cc)
hotfire_configure_target(hotfire_fuzz_tenants)
target_include_directories(hotfire_fuzz_tenants PUBLIC ${PROJECT_SOURCE_DIR}/server/include)
target_compile_options(hotfire_fuzz_tenants PRIVATE -fsanitize=fuzzer-no-link ${HOTFIRE_FUZZ_SANITIZERS})
target_link_libraries(hotfire_fuzz_tenants
  PUBLIC hotfire::formats hotfire::proto absl::status absl::statusor absl::strings absl::synchronization
         absl::flat_hash_map OpenSSL::Crypto
  PRIVATE absl::str_format)

# hotfire_add_fuzzer(<name> <libraries...>): the libFuzzer program <name> from <name>.cc.
function(hotfire_add_fuzzer name)
  add_executable(${name} ${name}.cc)
  hotfire_configure_target(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${HOTFIRE_FUZZ_SANITIZERS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE ${ARGN})
endfunction()

# Seeds in corpus/<target without _fuzzer>/: make_journal_corpus.py writes corpus/journal,
# make_corpus.py the others (from tests/data/ and configs/). Dictionaries beside them (*.dict).
hotfire_add_fuzzer(journal_decode_fuzzer hotfire::journal)          # DecodeLog on any bytes
hotfire_add_fuzzer(recording_csv_fuzzer hotfire::formats)           # CsvRecordingParser, split feeding
hotfire_add_fuzzer(labels_csv_fuzzer hotfire::formats)              # ParseLabelsCsv, write-back
hotfire_add_fuzzer(run_config_fuzzer hotfire::formats hotfire::core) # `hotfire config check`
hotfire_add_fuzzer(tenants_fuzzer hotfire_fuzz_tenants)             # ParseTenantsJson, LoadFromProto

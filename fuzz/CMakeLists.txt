# libFuzzer targets: cmake -DHOTFIRE_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++-14 in a build folder of
# their own (docs/durability.md, "Fuzzing the decoder"). Each target is instrumented with
# AddressSanitizer and UndefinedBehaviorSanitizer, and so is the library it exercises: libFuzzer
# is guided by the coverage of the code under test, not of the harness.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "HOTFIRE_FUZZ needs clang (libFuzzer), e.g. -DCMAKE_CXX_COMPILER=clang++-14; "
                      "this build uses ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER}")
endif()

set(HOTFIRE_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# The libraries under test get coverage instrumentation without libFuzzer's main.
foreach(library hotfire_journal hotfire_formats)
  target_compile_options(${library} PRIVATE -fsanitize=fuzzer-no-link ${HOTFIRE_FUZZ_SANITIZERS})
  target_link_options(${library} INTERFACE -fsanitize=address,undefined)
endforeach()

# journal_decode_fuzzer: DecodeLog on arbitrary bytes; seeds in corpus/journal
# (make_journal_corpus.py writes them).
add_executable(journal_decode_fuzzer journal_decode_fuzzer.cc)
hotfire_configure_target(journal_decode_fuzzer)
target_compile_options(journal_decode_fuzzer PRIVATE -fsanitize=fuzzer ${HOTFIRE_FUZZ_SANITIZERS})
target_link_options(journal_decode_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(journal_decode_fuzzer PRIVATE hotfire::journal)

# csv_recording_parser_fuzzer: CsvRecordingParser on arbitrary bytes, checking that a split
# anywhere gives what the whole input gives; seeds in corpus/csv_recording.
add_executable(csv_recording_parser_fuzzer csv_recording_parser_fuzzer.cc)
hotfire_configure_target(csv_recording_parser_fuzzer)
target_compile_options(csv_recording_parser_fuzzer PRIVATE -fsanitize=fuzzer ${HOTFIRE_FUZZ_SANITIZERS})
target_link_options(csv_recording_parser_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(csv_recording_parser_fuzzer PRIVATE hotfire::formats)

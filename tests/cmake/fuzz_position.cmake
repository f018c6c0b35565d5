# libFuzzer target for the NMEA / Velodyne position parsers (sources area).
# Needs clang (Debian clang-14 + libclang-rt-14-dev):
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DTERRAIND_FUZZ=ON
#   cmake --build build-fuzz --target fuzz_position
#   ctest --test-dir build-fuzz -R fuzz_position   # bounded run under ASan + UBSan
#   build-fuzz/tests/fuzz_position -max_len=1024 CORPUS_DIR ../shared/data/gnss-nmea   # longer, by hand
# The parsers are compiled into the target directly, instrumented, without the rest of hal.
if(TERRAIND_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TERRAIND_FUZZ needs clang (CXX=clang++-14), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_executable(fuzz_position
    ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_position.cpp
    ${PROJECT_SOURCE_DIR}/hal/src/position/nmea.cpp
    ${PROJECT_SOURCE_DIR}/hal/src/position/velodyne_position.cpp)
  target_include_directories(fuzz_position PRIVATE ${PROJECT_SOURCE_DIR}/hal/include
                             ${PROJECT_SOURCE_DIR}/pipeline/include)
  target_compile_options(fuzz_position PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=undefined)
  target_link_options(fuzz_position PRIVATE -fsanitize=fuzzer,address,undefined)
  terraind_warnings(fuzz_position)
  if(BUILD_TESTING)
    # Bounded run: real receiver logs and captures as seeds (read-only; new inputs go to a
    # corpus folder in the build tree), 20 s, any crash or sanitizer report fails the test.
    set(_corpus ${CMAKE_CURRENT_BINARY_DIR}/fuzz_position_corpus)
    add_test(NAME fuzz_position_corpus_dir
             COMMAND ${CMAKE_COMMAND} -E make_directory ${_corpus})
    add_test(NAME fuzz_position_bounded
             COMMAND fuzz_position -max_total_time=20 -max_len=1024 -timeout=5 ${_corpus}
                     ${TERRAIND_DATA_DIR}/gnss-nmea)
    set_tests_properties(fuzz_position_corpus_dir PROPERTIES FIXTURES_SETUP fuzz_position_dir)
    set_tests_properties(fuzz_position_bounded PROPERTIES FIXTURES_REQUIRED fuzz_position_dir
                         TIMEOUT 120 LABELS fuzz)
  endif()
endif()

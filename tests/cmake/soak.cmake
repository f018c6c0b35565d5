# Soak test (TERRAIND_SOAK=ON): the daemon fed the real HDL-32E capture in a loop over loopback
# UDP for TERRAIND_SOAK_SECONDS, memory, threads and descriptors watched from /proc (label
# `soak`; not part of the default suite). Run: ctest --test-dir build -L soak -V
option(TERRAIND_SOAK "Build and register the soak test (ctest label soak)" OFF)
if(TERRAIND_SOAK AND BUILD_TESTING)
  set(TERRAIND_SOAK_SECONDS 600 CACHE STRING "seconds the soak test feeds the daemon")
  add_executable(terraind_soak_test ${CMAKE_CURRENT_SOURCE_DIR}/soak/soak_daemon.cpp)
  target_include_directories(terraind_soak_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                             ${CMAKE_CURRENT_SOURCE_DIR}/unit)
  target_link_libraries(terraind_soak_test PRIVATE terraind_hal terraind_pipeline GTest::gtest
                        GTest::gtest_main Threads::Threads)
  target_compile_definitions(terraind_soak_test PRIVATE ${TERRAIND_TEST_DEFS})
  add_dependencies(terraind_soak_test terraind)
  terraind_warnings(terraind_soak_test)
  add_test(NAME daemon_soak COMMAND terraind_soak_test)
  math(EXPR soak_timeout "${TERRAIND_SOAK_SECONDS} + 120")
  set_tests_properties(daemon_soak PROPERTIES LABELS soak TIMEOUT ${soak_timeout}
                       ENVIRONMENT "TERRAIND_SOAK_SECONDS=${TERRAIND_SOAK_SECONDS}")
endif()

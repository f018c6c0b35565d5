# Daemon area: special test binaries and script tests (included by tests/CMakeLists.txt).
if(BUILD_TESTING)
  # systemd-analyze verify on the unit as installed into a temporary root.
  add_test(NAME daemon_systemd_unit_verify
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd/verify_unit.sh
                   ${PROJECT_BINARY_DIR} ${CMAKE_INSTALL_PREFIX})
  set_tests_properties(daemon_systemd_unit_verify PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()

if(BUILD_TESTING)
  # Zero heap allocations per scan in steady state (own binary: replaced operator new).
  add_executable(terraind_alloc_test ${CMAKE_CURRENT_SOURCE_DIR}/alloc/alloc_steady_state.cpp)
  target_include_directories(terraind_alloc_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(terraind_alloc_test PRIVATE terraind_daemon terraind_config terraind_hal
                        terraind_pipeline Threads::Threads)
  target_compile_definitions(terraind_alloc_test PRIVATE ${TERRAIND_TEST_DEFS})
  terraind_warnings(terraind_alloc_test)
  add_dependencies(terraind_tests terraind_alloc_test)
  add_test(NAME daemon_zero_alloc_steady_state
           COMMAND ${CMAKE_COMMAND} -DTERRAIND=$<TARGET_FILE:terraind>
                   -DALLOC_TEST=$<TARGET_FILE:terraind_alloc_test>
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DDATA_DIR=${TERRAIND_DATA_DIR}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/alloc-test
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/alloc/run_alloc_test.cmake)
  set_tests_properties(daemon_zero_alloc_steady_state PROPERTIES TIMEOUT 300)
endif()

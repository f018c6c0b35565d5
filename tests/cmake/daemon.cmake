# Daemon area: special test binaries and script tests (included by tests/CMakeLists.txt).
if(BUILD_TESTING)
  # systemd-analyze verify on the unit as installed into a temporary root.
  add_test(NAME daemon_systemd_unit_verify
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd/verify_unit.sh
                   ${PROJECT_BINARY_DIR} ${CMAKE_INSTALL_PREFIX})
  set_tests_properties(daemon_systemd_unit_verify PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()

# Grid-to-wheels tools: the test ECU program (the vehicle side of the local-socket CAN
# back-end) and the SemanticKITTI road-following report behind docs/can.md.
add_executable(terraind_test_ecu ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_ecu.cpp)
target_include_directories(terraind_test_ecu PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(terraind_test_ecu PRIVATE terraind_hal terraind_pipeline Threads::Threads)
terraind_warnings(terraind_test_ecu)

# Sampler area: the no-allocation check of the MRF samplers, its own binary because it
# replaces the global operator new (ctest -R mrf_no_allocation).
if(BUILD_TESTING)
  add_executable(terraind_mrf_alloc_test ${CMAKE_CURRENT_SOURCE_DIR}/alloc/mrf_no_allocation.cpp)
  target_include_directories(terraind_mrf_alloc_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(terraind_mrf_alloc_test PRIVATE terraind_pipeline Threads::Threads)
  target_compile_definitions(terraind_mrf_alloc_test PRIVATE ${TERRAIND_TEST_DEFS})
  terraind_warnings(terraind_mrf_alloc_test)
  add_test(NAME mrf_no_allocation COMMAND terraind_mrf_alloc_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(mrf_no_allocation PROPERTIES TIMEOUT 120)
endif()

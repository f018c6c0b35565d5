# Everything that touches the outside world. Vendor libraries are linked PRIVATE:
# hal headers expose plain types only.
file(GLOB_RECURSE TERRAIND_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(terraind_hal STATIC ${TERRAIND_HAL_SOURCES})
target_include_directories(terraind_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(terraind_hal
  PUBLIC terraind_pipeline
  PRIVATE PkgConfig::PCAP PkgConfig::GPIOD Boost::headers yaml-cpp Threads::Threads)
target_compile_definitions(terraind_hal PRIVATE BOOST_ASIO_NO_DEPRECATED)
terraind_warnings(terraind_hal)

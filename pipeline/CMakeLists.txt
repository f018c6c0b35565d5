# Pure computation: no I/O, no vendor headers (no Asio, libpcap, libgpiod, <linux/can.h>).
file(GLOB_RECURSE TERRAIND_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(terraind_pipeline STATIC ${TERRAIND_PIPELINE_SOURCES})
target_include_directories(terraind_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(terraind_pipeline PUBLIC Eigen3::Eigen Threads::Threads PRIVATE PkgConfig::HWY)
terraind_warnings(terraind_pipeline)
# Highway's foreach_target.h re-includes a kernel source by a path relative to an include dir.
target_include_directories(terraind_pipeline PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

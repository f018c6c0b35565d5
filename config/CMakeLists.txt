# The only library that touches YAML: schema, defaults, validation with key and line.
file(GLOB_RECURSE TERRAIND_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(terraind_config STATIC ${TERRAIND_CONFIG_SOURCES})
target_include_directories(terraind_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(terraind_config PUBLIC terraind_pipeline PRIVATE yaml-cpp)
terraind_warnings(terraind_config)

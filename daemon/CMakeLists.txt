# The terraind binary: CLI subcommands, config loading, threads, supervisor.
file(GLOB_RECURSE TERRAIND_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER TERRAIND_DAEMON_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(terraind_daemon STATIC ${TERRAIND_DAEMON_SOURCES})
target_include_directories(terraind_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(terraind_daemon
  PUBLIC terraind_config terraind_hal terraind_pipeline
  PRIVATE spdlog::spdlog Boost::headers PkgConfig::SYSTEMD Threads::Threads)
target_compile_definitions(terraind_daemon PRIVATE BOOST_ASIO_NO_DEPRECATED)
terraind_warnings(terraind_daemon)

add_executable(terraind ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
target_link_libraries(terraind PRIVATE terraind_daemon)
terraind_warnings(terraind)
install(TARGETS terraind RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# GCC 12's -Wnull-dereference fires inside inlined Boost.Asio 1.74 internals (scheduler.ipp);
# not our code, so it is switched off for the translation units that run an io_context.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/cmd_run.cpp
                            ${CMAKE_CURRENT_SOURCE_DIR}/src/telemetry.cpp
                            PROPERTIES COMPILE_OPTIONS "-Wno-null-dereference")

cmake_minimum_required(VERSION 3.25)
project(terraind VERSION 0.1.0 DESCRIPTION "Real-time MRF terrain classification daemon" LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
include(CTest)   # defines BUILD_TESTING (ON by default)
include(cmake/Warnings.cmake)

option(TERRAIND_BENCH "Build the terraind_bench Google Benchmark executable" ON)
option(TERRAIND_FUZZ "Build libFuzzer targets (needs clang-14 and libclang-rt-14-dev)" OFF)
option(TERRAIND_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(TERRAIND_SANITIZE_THREAD "Build with ThreadSanitizer (not together with TERRAIND_SANITIZE)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

if(TERRAIND_SANITIZE)
  # float-cast-overflow: a float out of an int's range turned into one (a far or NaN
  # coordinate made a cell index); GCC leaves it out of -fsanitize=undefined.
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer)
  # GCC 12 with the sanitizers reports libstdc++'s own std::regex internals as maybe
  # uninitialized (a false positive inside the standard headers).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
  # Tests that time real work against deadlines skip themselves (GTEST_SKIP) under the
  # sanitizers' slowdown; everything else runs.
  add_compile_definitions(TERRAIND_SANITIZED=1)
endif()

if(TERRAIND_SANITIZE_THREAD)
  if(TERRAIND_SANITIZE)
    message(FATAL_ERROR "TERRAIND_SANITIZE_THREAD and TERRAIND_SANITIZE cannot be combined: "
                        "ThreadSanitizer and AddressSanitizer exclude each other")
  endif()
  # The rings, the triple buffer, the worker pool's gate and barrier and the sampler's phases
  # are lock-free: ThreadSanitizer checks that every hand-over between threads is ordered by
  # their atomics. The whole suite runs under it, the daemon the end-to-end tests start too.
  # It does not model std::atomic_thread_fence (-Wtsan): WaitWord's fences only decide whether
  # a waker makes the futex call; no data is handed over through them.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12's flow warnings misfire inside Eigen's vectorised assignments once ThreadSanitizer
    # instruments them (array subscripts "outside" a 64-byte evaluator in ekf.cpp).
    add_compile_options(-Wno-maybe-uninitialized -Wno-array-bounds -Wno-stringop-overflow -Wno-tsan)
  endif()
  add_link_options(-fsanitize=thread)
  # Under ThreadSanitizer the pipeline runs 5-15 times slower: the tests that time the daemon's
  # CAN frames against its periods skip themselves there too (TERRAIND_SANITIZED_THREAD).
  add_compile_definitions(TERRAIND_SANITIZED=1 TERRAIND_SANITIZED_THREAD=1)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET libhwy)

add_subdirectory(pipeline)
add_subdirectory(hal)
add_subdirectory(config)
add_subdirectory(daemon)
add_subdirectory(systemd)

if(BUILD_TESTING OR TERRAIND_BENCH OR TERRAIND_FUZZ)
  add_subdirectory(tests)
endif()

# Folders that exist in this tree (models/ and labels/ land with the terrain area).
foreach(dir examples models labels)
  if(EXISTS ${PROJECT_SOURCE_DIR}/config/${dir})
    # beside the unit's configuration, whose relative paths name them; YAML and READMEs only
    install(DIRECTORY config/${dir} DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/terraind
            FILES_MATCHING PATTERN "*.yaml" PATTERN "*.md")
  endif()
endforeach()
install(FILES docs/terraind.dbc DESTINATION ${CMAKE_INSTALL_DATADIR}/terraind OPTIONAL)
# The unit's Documentation= points here.
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} FILES_MATCHING PATTERN "*.md" PATTERN "*.dbc"
        PATTERN "*.png")

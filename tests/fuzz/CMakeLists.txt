# libFuzzer targets for the pure parsers, built with clang-14 as a project of their own
# (the main build uses g++). Configured by tests/cmake/fuzz.cmake under TERRAIND_FUZZ=ON;
# by hand: cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14
cmake_minimum_required(VERSION 3.25)
project(terraind_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

get_filename_component(TERRAIND_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
find_package(yaml-cpp REQUIRED)

set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# The parsers under test, instrumented for coverage but without libFuzzer's main.
add_library(fuzz_parsers STATIC
  ${TERRAIND_ROOT}/hal/src/velodyne/decoder.cpp
  ${TERRAIND_ROOT}/hal/src/velodyne/unit_status.cpp
  ${TERRAIND_ROOT}/hal/src/velodyne/sensor_detect.cpp
  ${TERRAIND_ROOT}/hal/src/velodyne/calibration.cpp
  ${TERRAIND_ROOT}/hal/src/velodyne/xml_reader.cpp
  ${TERRAIND_ROOT}/hal/src/pcap/pcap_source.cpp
  ${TERRAIND_ROOT}/hal/src/position/nmea.cpp
  ${TERRAIND_ROOT}/hal/src/position/velodyne_position.cpp
  ${TERRAIND_ROOT}/hal/src/imu/xbus.cpp
  ${TERRAIND_ROOT}/pipeline/src/scan/scan_assembler.cpp)
target_include_directories(fuzz_parsers PUBLIC
  ${TERRAIND_ROOT}/hal/include ${TERRAIND_ROOT}/pipeline/include)
target_compile_options(fuzz_parsers PRIVATE -fsanitize=fuzzer-no-link ${SAN})
target_link_libraries(fuzz_parsers PUBLIC PkgConfig::PCAP yaml-cpp)

# The egomotion EKF and the moving-object tracker (pure computation, Eigen only).
find_package(Eigen3 REQUIRED)
add_library(fuzz_egomotion STATIC
  ${TERRAIND_ROOT}/pipeline/src/egomotion/ekf.cpp
  ${TERRAIND_ROOT}/pipeline/src/egomotion/geodetic.cpp
  ${TERRAIND_ROOT}/pipeline/src/egomotion/navigator.cpp
  ${TERRAIND_ROOT}/pipeline/src/egomotion/icp2d.cpp
  ${TERRAIND_ROOT}/pipeline/src/egomotion/label_memory.cpp
  ${TERRAIND_ROOT}/pipeline/src/egomotion/scan_matcher.cpp
  ${TERRAIND_ROOT}/pipeline/src/egomotion/virtual_scan.cpp
  ${TERRAIND_ROOT}/pipeline/src/tracking/tracker.cpp
  ${TERRAIND_ROOT}/pipeline/src/tracking/objects.cpp
  ${TERRAIND_ROOT}/pipeline/src/planner/planner.cpp
  ${TERRAIND_ROOT}/pipeline/src/planner/templates.cpp
  ${TERRAIND_ROOT}/pipeline/src/planner/goal.cpp)
target_include_directories(fuzz_egomotion PUBLIC ${TERRAIND_ROOT}/pipeline/include)
target_compile_options(fuzz_egomotion PRIVATE -fsanitize=fuzzer-no-link ${SAN})
target_link_libraries(fuzz_egomotion PUBLIC Eigen3::Eigen)
target_link_libraries(fuzz_parsers PUBLIC fuzz_egomotion)

# The terrain classifier with its MRF samplers (Highway's vectorised kernel included).
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET libhwy)
find_package(Threads REQUIRED)
file(GLOB FUZZ_TERRAIN_SOURCES ${TERRAIND_ROOT}/pipeline/src/terrain/*.cpp ${TERRAIND_ROOT}/pipeline/src/mrf/*.cpp)
add_library(fuzz_terrain_lib STATIC ${FUZZ_TERRAIN_SOURCES} ${TERRAIND_ROOT}/pipeline/src/worker_pool.cpp)
target_include_directories(fuzz_terrain_lib PUBLIC ${TERRAIND_ROOT}/pipeline/include
                           PRIVATE ${TERRAIND_ROOT}/pipeline/src)
target_compile_options(fuzz_terrain_lib PRIVATE -fsanitize=fuzzer-no-link ${SAN})
target_link_libraries(fuzz_terrain_lib PUBLIC Eigen3::Eigen Threads::Threads PRIVATE PkgConfig::HWY)

# The YAML readers: configuration, model files, label maps.
file(GLOB FUZZ_CONFIG_SOURCES ${TERRAIND_ROOT}/config/src/*.cpp)
add_library(fuzz_config_lib STATIC ${FUZZ_CONFIG_SOURCES})
target_include_directories(fuzz_config_lib PUBLIC ${TERRAIND_ROOT}/config/include)
target_compile_options(fuzz_config_lib PRIVATE -fsanitize=fuzzer-no-link ${SAN})
target_link_libraries(fuzz_config_lib PUBLIC fuzz_terrain_lib fuzz_egomotion yaml-cpp)

foreach(t fuzz_velodyne_decoder fuzz_scan_assembler fuzz_pcap_source fuzz_calibration_xml fuzz_position fuzz_xbus fuzz_ekf
        fuzz_tracking fuzz_planner fuzz_terrain fuzz_config)
  add_executable(${t} ${t}.cpp)
  target_include_directories(${t} PRIVATE ${TERRAIND_ROOT}/hal/src/velodyne)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer ${SAN})
  target_link_options(${t} PRIVATE -fsanitize=fuzzer ${SAN})
  target_link_libraries(${t} PRIVATE fuzz_parsers)
endforeach()
target_link_libraries(fuzz_terrain PRIVATE fuzz_terrain_lib fuzz_egomotion)
target_link_libraries(fuzz_config PRIVATE fuzz_config_lib)

# Fuzz targets (TERRAIND_FUZZ=ON): a clang-14 sub-build of tests/fuzz with libFuzzer,
# AddressSanitizer and UBSan, and one bounded ctest run per target (label `fuzz`).
# Longer runs by hand: build/fuzz/fuzz_velodyne_decoder -max_total_time=3600 CORPUS_DIR
if(TERRAIND_FUZZ)
  include(ExternalProject)
  find_program(TERRAIND_CLANGXX NAMES clang++-14 clang++ REQUIRED)
  set(TERRAIND_FUZZ_DIR ${CMAKE_BINARY_DIR}/fuzz)
  set(TERRAIND_FUZZ_TARGETS fuzz_velodyne_decoder fuzz_scan_assembler fuzz_pcap_source fuzz_calibration_xml
      fuzz_position fuzz_xbus fuzz_ekf fuzz_tracking fuzz_planner fuzz_terrain fuzz_config)
  ExternalProject_Add(terraind_fuzz
    SOURCE_DIR ${PROJECT_SOURCE_DIR}/tests/fuzz
    BINARY_DIR ${TERRAIND_FUZZ_DIR}
    CMAKE_ARGS -DCMAKE_CXX_COMPILER=${TERRAIND_CLANGXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON)
  if(BUILD_TESTING)
    set(TERRAIND_FUZZ_SECONDS 20 CACHE STRING "seconds per fuzz target in the ctest run")
    # Seeds: the real captures for the pcap reader (cut to 8 KiB by -max_len) and the real
    # db.xml files (read only); new inputs go to a writable corpus folder in the build tree.
    set(seed_fuzz_velodyne_decoder "")
    set(seed_fuzz_pcap_source ${TERRAIND_DATA_DIR}/velodyne/pcap)
    set(seed_fuzz_calibration_xml ${TERRAIND_DATA_DIR}/velodyne/calibration)
    # NMEA / position packets: gpsd's receiver logs (each cut to 1 KiB by -max_len).
    set(seed_fuzz_position ${TERRAIND_DATA_DIR}/gnss-nmea)
    # Xbus: the five MTi captures (output.bin, outputconfig.bin; cut to 4 KiB by -max_len).
    set(seed_fuzz_xbus ${TERRAIND_DATA_DIR}/imu-xsens-mtdata2/1 ${TERRAIND_DATA_DIR}/imu-xsens-mtdata2/5)
    set(len_fuzz_velodyne_decoder 1400)
    # scan assembly: a 4-byte header, then up to 511 packets of 8-byte records
    set(len_fuzz_scan_assembler 4096)
    set(seed_fuzz_scan_assembler "")
    set(len_fuzz_pcap_source 8192)
    set(len_fuzz_calibration_xml 65536)
    set(len_fuzz_position 1024)
    set(len_fuzz_xbus 4096)
    set(len_fuzz_ekf 2600)
    set(seed_fuzz_ekf "")
    set(len_fuzz_tracking 2100)
    set(seed_fuzz_tracking "")
    # the planner: a 39x39-cell grid's labels, then up to 24 moving objects
    set(len_fuzz_planner 2600)
    set(seed_fuzz_planner "")
    # the terrain classifier: up to 455 points of 18 bytes, in up to four scans; long inputs
    # from the start (libFuzzer would otherwise begin with a few points and grow them slowly)
    set(len_fuzz_terrain 8192)
    set(opts_fuzz_terrain -len_control=0)
    # ... seeded with consecutive real scans cut to fit (tests/fuzz/terrain_seeds.py), from
    # which the registration starts on a real scene and motion
    set(seed_fuzz_terrain ${TERRAIND_FUZZ_DIR}/seed_fuzz_terrain)
    find_program(TERRAIND_PYTHON3 NAMES python3 REQUIRED)
    file(GLOB kitti_sequences ${TERRAIND_DATA_DIR}/semantickitti/sequences/*)
    add_test(NAME fuzz_terrain_seeds
      COMMAND ${TERRAIND_PYTHON3} ${PROJECT_SOURCE_DIR}/tests/fuzz/terrain_seeds.py
              ${TERRAIND_FUZZ_DIR}/seed_fuzz_terrain ${kitti_sequences})
    set_tests_properties(fuzz_terrain_seeds PROPERTIES LABELS fuzz FIXTURES_SETUP terraind_fuzz_corpus)
    # the YAML readers: the shipped configurations, models and label maps (read only)
    set(len_fuzz_config 16384)
    set(seed_fuzz_config ${PROJECT_SOURCE_DIR}/config/examples ${PROJECT_SOURCE_DIR}/config/models
        ${PROJECT_SOURCE_DIR}/config/labels)
    add_test(NAME fuzz_corpus_dirs
      COMMAND ${CMAKE_COMMAND} -E make_directory ${TERRAIND_FUZZ_DIR}/corpus_fuzz_velodyne_decoder
              ${TERRAIND_FUZZ_DIR}/corpus_fuzz_scan_assembler
              ${TERRAIND_FUZZ_DIR}/corpus_fuzz_pcap_source ${TERRAIND_FUZZ_DIR}/corpus_fuzz_calibration_xml
              ${TERRAIND_FUZZ_DIR}/corpus_fuzz_position ${TERRAIND_FUZZ_DIR}/corpus_fuzz_xbus
              ${TERRAIND_FUZZ_DIR}/corpus_fuzz_ekf ${TERRAIND_FUZZ_DIR}/corpus_fuzz_tracking
              ${TERRAIND_FUZZ_DIR}/corpus_fuzz_planner ${TERRAIND_FUZZ_DIR}/corpus_fuzz_terrain
              ${TERRAIND_FUZZ_DIR}/corpus_fuzz_config)
    set_tests_properties(fuzz_corpus_dirs PROPERTIES LABELS fuzz FIXTURES_SETUP terraind_fuzz_corpus)
    foreach(t ${TERRAIND_FUZZ_TARGETS})
      add_test(NAME ${t}
        COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                ${TERRAIND_FUZZ_DIR}/${t} -max_total_time=${TERRAIND_FUZZ_SECONDS}
                -max_len=${len_${t}} ${opts_${t}} -rss_limit_mb=2048 -print_final_stats=1
                ${TERRAIND_FUZZ_DIR}/corpus_${t} ${seed_${t}})
      set_tests_properties(${t} PROPERTIES LABELS fuzz TIMEOUT 300
                           FIXTURES_REQUIRED terraind_fuzz_corpus)
    endforeach()
  endif()
endif()

# Sensor sources area (UDP, pcap writer, scan folders, position/NMEA parsers).
# Its tests read captures with libpcap directly, independently of the project's reader.
if(BUILD_TESTING)
  target_link_libraries(terraind_tests PRIVATE PkgConfig::PCAP)
endif()

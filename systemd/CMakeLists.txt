# systemd unit, sysusers and tmpfiles entries (generated with the install prefix).
# `cmake -DCMAKE_INSTALL_PREFIX=P ... && cmake --install build` gives
# P/lib/systemd/system/terraind.service with ExecStart P/bin/terraind, reading
# <sysconfdir>/terraind/terraind.yaml (systemd/terraind.yaml: config/examples/hdl32e.yaml's
# sensor and terrain sections with the vehicle's CAN, real-time threads and status endpoint).
# The configuration goes to the absolute sysconfdir the unit names (/etc for prefix /usr,
# /etc/opt/terraind for /opt/terraind, P/etc otherwise), not to P/etc.
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/terraind.service.in
               ${CMAKE_CURRENT_BINARY_DIR}/terraind.service @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/terraind.service DESTINATION lib/systemd/system)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/terraind.sysusers.conf
        DESTINATION lib/sysusers.d RENAME terraind.conf)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/terraind.tmpfiles.conf
        DESTINATION lib/tmpfiles.d RENAME terraind.conf)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/terraind.yaml
        DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/terraind)

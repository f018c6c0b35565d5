# systemd unit, sysusers and tmpfiles entries (generated with the install prefix).

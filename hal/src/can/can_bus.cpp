// Back-end selection from the plain options (DESIGN.md: can.backend socketcan | log | socket).
#include "terraind/hal/can_bus.hpp"

namespace terraind::hal {

std::unique_ptr<CanBus> open_can_bus(const CanBusOptions& opt) {
  if (opt.backend == "socketcan") return open_socketcan(opt.interface);
  if (opt.backend == "log") return open_can_log(opt.log_path, opt.interface);
  if (opt.backend == "socket") return open_can_socket(opt.socket_address);
  throw CanOpenError("can: unknown backend '" + opt.backend + "' (expected socketcan, log or socket)");
}

}  // namespace terraind::hal

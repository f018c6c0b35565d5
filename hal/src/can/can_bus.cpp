// Back-end selection from the plain options (DESIGN.md: can.backend socketcan | log | socket).
#include "terraind/hal/can_bus.hpp"

namespace terraind::hal {

void count_can_error_frame(const CanFrame& f, CanBusStats& s) {
  ++s.error_frames;
  const std::uint32_t c = f.id;
  if ((c & kCanErrBusOff) != 0) ++s.bus_off;
  if ((c & kCanErrTxTimeout) != 0) ++s.tx_timeouts;
  if ((c & kCanErrAck) != 0) ++s.no_ack;
  if ((c & kCanErrCrtl) != 0 && f.dlc >= 2 &&
      (f.data[1] & (kCanErrCrtlTxPassive | kCanErrCrtlRxPassive | kCanErrCrtlTxWarning |
                    kCanErrCrtlRxWarning)) != 0) {
    ++s.error_passive;
  }
}

std::unique_ptr<CanBus> open_can_bus(const CanBusOptions& opt) {
  if (opt.backend == "socketcan") return open_socketcan(opt.interface);
  if (opt.backend == "log") return open_can_log(opt.log_path, opt.interface);
  if (opt.backend == "socket") return open_can_socket(opt.socket_address);
  throw CanOpenError("can: unknown backend '" + opt.backend + "' (expected socketcan, log or socket)");
}

}  // namespace terraind::hal

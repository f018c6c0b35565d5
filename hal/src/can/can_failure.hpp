// The last failure of a CAN back-end, kept without allocation where a frame is refused (the
// perception thread's per-scan path); CanBus::error() formats it only when asked.
#pragma once

#include <cstring>
#include <string>

namespace terraind::hal {

struct CanFailure {
  const char* what = nullptr;  ///< a literal ("write failed", "dlc above 8"); nullptr before any
  int err = 0;                 ///< its errno, 0 when none goes with it

  void set(const char* w, int e = 0) noexcept {
    what = w;
    err = e;
  }
  /// "BACKEND: WHAT WHERE[: strerror]", empty before any failure.
  [[nodiscard]] std::string text(const char* backend, const std::string& where) const {
    if (what == nullptr) return {};
    std::string s = std::string(backend) + ": " + what + " " + where;
    if (err != 0) s += std::string(": ") + std::strerror(err);
    return s;
  }
};

}  // namespace terraind::hal

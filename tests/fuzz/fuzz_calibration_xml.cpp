// libFuzzer target: the strict XML reader and the db.xml calibration loader on arbitrary
// text. Either a calibration or a CalibrationError; never a crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "terraind/hal/velodyne/calibration.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto cal = terraind::hal::velodyne::parse_db_xml(text, "fuzz");
    if (cal.lasers.empty()) __builtin_trap();
  } catch (const terraind::hal::velodyne::CalibrationError&) {
  }
  return 0;
}

// libFuzzer target for the Xsens Xbus framer and the MTData2 / output-configuration payload
// parsers (hal/src/imu). Built by tests/fuzz/CMakeLists.txt under -DTERRAIND_FUZZ=ON. Any input
// is (a) a serial byte stream, fed to the framer in chunks whose sizes the input's first byte
// picks, each message handed out decoded, and (b) one MTData2 payload and one output
// configuration on its own. Besides ASan/UBSan findings, a framer that loses a byte without
// counting it, or a message that breaks its own framing rules, stops the run.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

#include "terraind/hal/xbus.hpp"
#include "fuzz_util.hpp"

namespace xbus = terraind::hal::xbus;

namespace {

using terraind::fuzz::check;

void check_mtdata2(std::span<const std::uint8_t> payload) {
  xbus::MtData2 m;
  const xbus::ParseResult r = xbus::parse_mtdata2(payload, m);
  check(r.error != nullptr);
  check(m.unknown_items <= m.item_count);
  check(m.item_count <= payload.size() / 3);
  if (r.status == xbus::Status::Ok) {
    check(m.gnss_sat_info.num_svs <= 61);  // 8 + 4 n bytes in an item of at most 255
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  check_mtdata2({data, size});
  xbus::OutputConfiguration cfg;
  const xbus::ParseResult r = xbus::parse_output_configuration({data, size}, cfg);
  check(r.status != xbus::Status::Ok || cfg.count * 4 == size);

  const std::size_t chunk = size > 0 ? 1 + data[0] % 64 : 1;
  xbus::Framer f;
  std::size_t message_bytes = 0;
  std::size_t fed = 0;
  while (fed < size) {
    const std::size_t k = f.write(data + fed, std::min(chunk, size - fed));
    check(k > 0);
    fed += k;
    xbus::Message m;
    while (f.next(m)) {
      check(m.payload.size() <= xbus::kMaxPayload);
      message_bytes += m.wire_bytes;
      check(m.wire_bytes == m.payload.size() + 5 || m.wire_bytes == m.payload.size() + 7);
      if (m.mid == static_cast<std::uint8_t>(xbus::Mid::MtData2)) check_mtdata2(m.payload);
    }
  }
  // Every byte written is in a message, counted as skipped, or still pending.
  check(message_bytes + f.counters().skipped_bytes + f.pending() == size);
  return 0;
}

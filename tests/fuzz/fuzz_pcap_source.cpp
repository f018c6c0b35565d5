// libFuzzer target: the pcap/pcapng reader on arbitrary files (through an in-memory file
// descriptor, so no disk is touched) and the link/IPv4/UDP frame parser on arbitrary frames.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "terraind/hal/pcap_source.hpp"

using namespace terraind::hal;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  UdpView v;
  for (LinkType l : {LinkType::Ethernet, LinkType::LinuxSll, LinkType::LinuxSll2}) {
    if (parse_udp_frame(data, size, l, v) == FrameStatus::Udp &&
        v.payload_offset + v.payload_size > size) {
      __builtin_trap();  // a payload outside the frame
    }
  }
  static const int fd = memfd_create("fuzz-pcap", 0);
  if (fd < 0) return 0;
  if (ftruncate(fd, 0) != 0 || pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) return 0;
  try {
    PcapSource src({.file = "/proc/self/fd/" + std::to_string(fd), .dst_port = 0});
    auto d = std::make_unique<Datagram>();
    for (int i = 0; i < 10000 && src.next(*d, 0) == ReadStatus::Ok; ++i) {
      if (d->size > kMaxDatagramBytes) __builtin_trap();
    }
  } catch (const std::runtime_error&) {
    // Not a capture, or an unsupported link type: reported at open.
  }
  return 0;
}

// libFuzzer target for the moving-object tracker (pipeline/tracking/tracker.hpp), fed as the
// terrain stage feeds it: any input is a sequence of 21-byte records, each either one detection
// of the scan being built (position, orientation and size as raw floats: NaN, infinities, huge
// numbers included; its class from a byte) or the end of a scan (a time step, forward or back,
// and the egomotion as raw floats, or none). After every scan the tracks must be finite with
// symmetric covariances, the trail prior finite and >= 0, the overlay made of valid codes, and
// the counts consistent. Built by tests/fuzz/CMakeLists.txt under -DTERRAIND_FUZZ=ON.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "terraind/pipeline/tracking/tracker.hpp"
#include "fuzz_util.hpp"

namespace tk = terraind::tracking;

using terraind::fuzz::check;
using terraind::fuzz::f32;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kRecord = 21;
  tk::TrackerConfig cfg;
  cfg.max_tracks = 8;
  cfg.max_detections = 16;
  cfg.max_lost_trails = 4;
  cfg.trail_capacity = 8;
  static tk::Tracker* tracker = nullptr;  // one per process: its tables are large
  static const terraind::GridGeometry g = terraind::GridGeometry::from_size(20.0, 0.51282);
  static std::vector<float> prior(static_cast<std::size_t>(g.num_cells()));
  static std::vector<terraind::terrain::Overlay> overlay(static_cast<std::size_t>(g.num_cells()));
  static std::vector<tk::TrailEntry> pred;
  if (tracker == nullptr) {
    tracker = new tk::Tracker(cfg);
    pred.resize(static_cast<std::size_t>(tracker->prediction_steps()));
  }
  tracker->reset();
  std::vector<tk::Detection> dets;
  std::int64_t t = 0;
  for (std::size_t at = 0; at + kRecord <= size; at += kRecord) {
    const std::uint8_t* r = data + at;
    if ((r[0] & 1) == 0) {
      tk::Detection d;
      d.x_m = f32(r + 1);
      d.y_m = f32(r + 5);
      d.yaw_rad = f32(r + 9);
      d.length_m = f32(r + 13);
      d.width_m = f32(r + 17);
      d.cls = static_cast<tk::ObjectClass>(r[0] >> 5);  // 0-7: Other, Vehicle, Pedestrian and invalid codes
      d.top_m = 1.5F;
      if (dets.size() < 64) dets.push_back(d);
      continue;
    }
    const std::int64_t step = static_cast<std::int64_t>(r[1] | (r[2] << 8)) * 100'000;  // up to 6.5 s
    t += (r[0] & 2) != 0 ? -step : step;
    const terraind::egomotion::Pose2d motion{f32(r + 3), f32(r + 7), f32(r + 11)};
    tracker->update(dets, t, (r[0] & 4) != 0 ? nullptr : &motion);
    dets.clear();
    const tk::TrackerStats& s = tracker->stats();
    check(s.active == static_cast<int>(tracker->tracks().size()));
    check(s.moving <= s.active && s.active <= cfg.max_tracks);
    for (const tk::Track& k : tracker->tracks()) {
      check(k.x.allFinite() && k.P.allFinite());
      for (int i = 0; i < 4; ++i) {
        check(k.P(i, i) >= 0.0);
        for (int j = 0; j < i; ++j) check(k.P(i, j) == k.P(j, i));
      }
      const int n = tracker->predict(k, pred);
      check(n >= 0 && n <= tracker->prediction_steps());
    }
    tracker->trail_prior(g, prior);
    for (const float v : prior) check(std::isfinite(v) && v >= 0.0F);
    tracker->overlay(g, overlay);
    for (const auto o : overlay) check(static_cast<unsigned>(o) <= 2U);
  }
  return 0;
}

// Sensor recognition (issue 2). Evidence, each of which may be absent:
//  - blocks with id 0xDDFF exist only on the HDL-64E;
//  - the packet period: an HDL-32E firing block lasts 46.08 us, a VLP-16 block 110.592 us,
//    so 12 blocks take 553 us / 1327 us (twice as many packets in dual-return mode),
//    independent of the rotation rate;
//  - product byte 0x22 says VLP-16; 0x21 says HDL-32E *or* early VLP-16 firmware;
//  - the calibration's laser count (64 / 32 / 16).
// Evidence that points at different sensors is reported as ambiguous.
#include "terraind/hal/velodyne/sensor_detect.hpp"

#include <cmath>
#include <vector>

#include "terraind/hal/velodyne/decoder.hpp"

namespace terraind::hal::velodyne {

namespace {
constexpr double kHdl32PacketUs = 12 * 46.08;
constexpr double kVlp16PacketUs = 12 * 110.592;
}  // namespace

void SensorDetector::add_packet(const std::uint8_t* data, std::size_t size,
                                std::int64_t arrival_ns) {
  PacketInfo info;
  if (!inspect_packet(data, size, SensorModel::Hdl32e, info)) return;
  ++packets_;
  if (info.lower_blocks > 0) ++lower_block_packets_;
  if (info.factory_product == kProductHdl32e) ++product_21_;
  else if (info.factory_product == kProductVlp16) ++product_22_;
  else ++other_product_;
  if (info.factory_return == kFactoryDual) ++dual_packets_;
  if (packets_ > 1) {
    const auto d = static_cast<std::int64_t>(info.gps_us_past_hour) -
                   static_cast<std::int64_t>(last_gps_us_);
    if (d > 0 && d < 20'000) {
      gps_sum_us_ += static_cast<double>(d);
      ++gps_intervals_;
    }
    const std::int64_t da = arrival_ns - last_arrival_ns_;
    if (da > 0 && da < 20'000'000) {
      arrival_sum_ns_ += static_cast<double>(da);
      ++arrival_intervals_;
    }
  }
  last_gps_us_ = info.gps_us_past_hour;
  last_arrival_ns_ = arrival_ns;
}

DetectResult SensorDetector::result() const {
  DetectResult r;
  if (packets_ == 0) {
    r.reason = "no Velodyne data packets seen";
    return r;
  }
  struct Vote {
    std::vector<SensorModel> models;
    std::string what;
  };
  std::vector<Vote> votes;
  const bool has_lower = lower_block_packets_ * 2 > packets_;
  if (has_lower) {
    votes.push_back({{SensorModel::Hdl64e}, "lower blocks (0xDDFF) present: HDL-64E"});
  } else {
    const bool dual = dual_packets_ * 2 > packets_;
    double period_us = 0.0;
    std::string clock;
    if (gps_intervals_ * 2 >= packets_ && gps_intervals_ > 0) {
      period_us = gps_sum_us_ / static_cast<double>(gps_intervals_);
      clock = "GPS time";
    } else if (arrival_intervals_ > 0) {
      period_us = arrival_sum_ns_ / static_cast<double>(arrival_intervals_) / 1000.0;
      clock = "arrival time";
    }
    if (period_us > 0.0) {
      const double per_firing = period_us * (dual ? 2.0 : 1.0);
      const std::string rate = std::to_string(static_cast<int>(std::lround(1e6 / period_us))) +
                               " packets/s (" + clock + ")";
      if (std::abs(per_firing - kHdl32PacketUs) < 0.15 * kHdl32PacketUs) {
        votes.push_back({{SensorModel::Hdl32e}, rate + ": HDL-32E"});
      } else if (std::abs(per_firing - kVlp16PacketUs) < 0.15 * kVlp16PacketUs) {
        votes.push_back({{SensorModel::Vlp16}, rate + ": VLP-16"});
      } else {
        votes.push_back({{}, rate + " fits no known sensor"});
      }
    }
    if (product_22_ * 2 > packets_) {
      votes.push_back({{SensorModel::Vlp16}, "product byte 0x22: VLP-16"});
    } else if (product_21_ * 2 > packets_) {
      votes.push_back({{SensorModel::Hdl32e, SensorModel::Vlp16},
                       "product byte 0x21: HDL-32E or early VLP-16"});
    }
  }
  if (calibration_lasers_ == 64) {
    votes.push_back({{SensorModel::Hdl64e}, "calibration has 64 lasers"});
  } else if (calibration_lasers_ == 32) {
    votes.push_back({{SensorModel::Hdl32e}, "calibration has 32 lasers"});
  } else if (calibration_lasers_ == 16) {
    votes.push_back({{SensorModel::Vlp16}, "calibration has 16 lasers"});
  } else if (calibration_lasers_ != 0) {
    votes.push_back({{}, "calibration has " + std::to_string(calibration_lasers_) + " lasers"});
  }
  std::string all;
  for (const auto& v : votes) all += (all.empty() ? "" : "; ") + v.what;
  // Intersect the candidate sets.
  std::vector<SensorModel> cand = {SensorModel::Hdl64e, SensorModel::Hdl32e, SensorModel::Vlp16};
  for (const auto& v : votes) {
    std::vector<SensorModel> next;
    for (auto m : cand) {
      for (auto n : v.models) {
        if (m == n) next.push_back(m);
      }
    }
    cand = next;
  }
  if (cand.size() == 1 && !votes.empty()) {
    r.model = cand.front();
    r.reason = all;
    return r;
  }
  r.reason = (cand.empty() ? "evidence disagrees: " : "evidence is not enough: ") +
             (all.empty() ? std::string("nothing decisive") : all);
  return r;
}

}  // namespace terraind::hal::velodyne

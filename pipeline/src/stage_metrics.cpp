#include "terraind/pipeline/stage_metrics.hpp"

#include <bit>
#include <cmath>

namespace terraind {

namespace {
// lo(b) = 1 us * 2^(b / 8), precomputed once so record() needs no transcendental function.
struct Edges {
  std::array<std::int64_t, DurationHistogram::kBuckets> upper{};
  Edges() {
    for (int b = 0; b < DurationHistogram::kBuckets; ++b) {
      upper[static_cast<std::size_t>(b)] = static_cast<std::int64_t>(
          std::llround(1000.0 * std::exp2(static_cast<double>(b) / DurationHistogram::kPerOctave)));
    }
  }
};
const Edges& edges() {
  static const Edges e;
  return e;
}
}  // namespace

std::int64_t DurationHistogram::bucket_upper_ns(int b) noexcept {
  return edges().upper[static_cast<std::size_t>(b)];
}

int DurationHistogram::bucket_of(std::int64_t ns) noexcept {
  if (ns <= 1000) return 0;
  // Start from the octave (bit width of ns / 1000) and walk the at most 8 edges inside it.
  const auto us = static_cast<std::uint64_t>(ns) / 1000U;
  int b = (static_cast<int>(std::bit_width(us)) - 1) * kPerOctave;
  if (b >= kBuckets) return kBuckets - 1;
  const auto& up = edges().upper;
  while (b < kBuckets - 1 && up[static_cast<std::size_t>(b)] < ns) ++b;
  return b;
}

void DurationHistogram::record(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  buckets_[static_cast<std::size_t>(bucket_of(ns))].add();
  count_.add();
  sum_ns_.add(static_cast<std::uint64_t>(ns));
  if (static_cast<std::uint64_t>(ns) > max_ns_.get()) max_ns_.set(static_cast<std::uint64_t>(ns));
}

std::int64_t DurationHistogram::quantile_ns(double q) const noexcept {
  std::uint64_t total = 0;
  for (const auto& c : buckets_) total += c.get();
  if (total == 0) return 0;
  // Rank of the quantile among the samples (1-based, nearest-rank definition).
  auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(total)));
  if (rank < 1) rank = 1;
  std::uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += buckets_[static_cast<std::size_t>(b)].get();
    if (seen >= rank) {
      const std::int64_t up = bucket_upper_ns(b);
      return up < max_ns() ? up : max_ns();
    }
  }
  return max_ns();
}

std::string_view stage_name(Stage s) noexcept {
  switch (s) {
    case Stage::Decode: return "decode";
    case Stage::Assemble: return "assemble";
    case Stage::Classify: return "classify";
    case Stage::Plan: return "plan";
    case Stage::Command: return "command";
    case Stage::EndToEnd: return "end_to_end";
  }
  return "?";
}

std::string_view drop_reason_name(DropReason r) noexcept {
  switch (r) {
    case DropReason::RingFull: return "ring_full";
    case DropReason::Oversized: return "oversized";
    case DropReason::NotLidar: return "not_lidar";
    case DropReason::Malformed: return "malformed";
    case DropReason::NoDecoder: return "no_decoder";
    case DropReason::Late: return "late_or_duplicate";
    case DropReason::OtherSender: return "other_sender";
  }
  return "?";
}

std::string_view nav_sensor_name(NavSensor s) noexcept {
  switch (s) {
    case NavSensor::Imu: return "imu";
    case NavSensor::Gps: return "gps";
    case NavSensor::Lidar: return "lidar";
    case NavSensor::Radar: return "radar";
  }
  return "?";
}

}  // namespace terraind

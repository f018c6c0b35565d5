#include "terraind/hal/vehicle_link.hpp"

namespace terraind::hal {

VehicleLink::VehicleLink(CanBus& bus, VehicleGpio* gpio, vehicle::VehicleController& controller,
                         std::uint32_t drive_command_id, std::uint32_t status_id)
    : bus_(bus),
      gpio_(gpio),
      controller_(controller),
      drive_id_(drive_command_id),
      status_id_(status_id),
      bus_trouble_seen_(bus.stats().bus_off + bus.stats().error_passive) {
  if (gpio_ != nullptr) gpio_->set_system_ok(false);
}

VehicleLink::~VehicleLink() {
  if (gpio_ != nullptr) gpio_->set_system_ok(false);
}

void VehicleLink::send(const vehicle::ControllerOutput& out, std::int64_t stamp_ns) {
  CanFrame f;
  f.id = drive_id_;
  f.dlc = static_cast<std::uint8_t>(vehicle::kFrameBytes);
  f.stamp_ns = stamp_ns;
  f.data = out.drive_bytes;
  const std::uint64_t failures_before = stats_.send_failures;
  if (bus_.send(f) == 1) {
    ++stats_.drive_frames;
    if (out.command.mode != vehicle::DriveMode::Drive) ++stats_.stop_frames;
  } else {
    ++stats_.send_failures;
  }
  f.id = status_id_;
  f.data = out.status_bytes;
  if (bus_.send(f) != 1) ++stats_.send_failures;
  if (stats_.send_failures != failures_before) controller_.report_bus_error();  // once a tick
}

namespace {
/// Frames read per tick at most: the controller's error frames come one per state change, and
/// SocketCAN delivers no data frames to this socket (socketcan.cpp); a flood waits for the next.
constexpr int kMaxReceivedPerTick = 32;
}  // namespace

const vehicle::ControllerOutput& VehicleLink::tick(std::int64_t now_ns, std::int64_t stamp_ns) {
  ++stats_.ticks;
  for (int i = 0; i < kMaxReceivedPerTick; ++i) {
    CanFrame f;
    if (bus_.receive(f, 0) != 1) break;
  }
  const CanBusStats& b = bus_.stats();
  if (b.bus_off + b.error_passive != bus_trouble_seen_) {
    bus_trouble_seen_ = b.bus_off + b.error_passive;
    controller_.report_bus_error();  // in this tick's Status frame
  }
  if (gpio_ != nullptr) {
    const int e = gpio_->read_estop();
    if (e < 0) ++stats_.estop_read_errors;
    controller_.set_estop(e != 0);  // unreadable = active (fail-safe)
    pulse_edges_ = gpio_->poll_speed_pulses();  // 0 without a pulse line
    pulse_polled_ns_ = now_ns;
  }
  const vehicle::ControllerOutput& out = controller_.step(now_ns);
  send(out, stamp_ns);
  if (gpio_ != nullptr) gpio_->set_system_ok(out.system_ok && !shut_down_);
  return out;
}

void VehicleLink::shutdown(std::int64_t now_ns, std::int64_t stamp_ns) {
  shut_down_ = true;
  if (gpio_ != nullptr) gpio_->set_system_ok(false);
  // A stop with a fresh counter: a plan without an admissible template makes the controller
  // send stop (or emergency stop while the input is active) whatever it decided before.
  vehicle::PlanCommand none;
  controller_.on_plan(now_ns, none, false);
  send(controller_.step(now_ns), stamp_ns);
}

}  // namespace terraind::hal

// Shared start-up pieces of `terraind run` and `terraind replay`: the logger and the
// configuration summary. Start-up tier: allocates, may throw.
#pragma once

#include <memory>
#include <string>

#include "terraind/config/config.hpp"
#include "terraind/daemon/stages.hpp"
#include "terraind/pipeline/rt_log.hpp"

namespace spdlog {
class logger;
}

namespace terraind::daemon {

/// spdlog asynchronous logger to stderr (its own queue and thread; records of the real-time
/// threads reach it through RtLog rings drained by the telemetry thread).
std::shared_ptr<spdlog::logger> make_logger(const config::LogConfig& cfg);
LogLevel rt_level(const std::string& level);
/// Writes a record of a real-time thread's RtLog to the logger at the record's own level
/// (terminating its text first, whatever wrote the slot).
void write_record(spdlog::logger& log, LogRecord& record);
/// Logs which stages run and which are absent (once, at start-up).
void log_stages(spdlog::logger& log, const Stages& stages);

}  // namespace terraind::daemon

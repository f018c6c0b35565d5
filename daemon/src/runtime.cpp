#include "terraind/daemon/runtime.hpp"

#include <spdlog/async.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace terraind::daemon {

std::shared_ptr<spdlog::logger> make_logger(const config::LogConfig& cfg) {
  if (!spdlog::thread_pool()) spdlog::init_thread_pool(8192, 1);
  auto existing = spdlog::get("terraind");
  if (existing) return existing;
  auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  auto logger = std::make_shared<spdlog::async_logger>(
      "terraind", sink, spdlog::thread_pool(), spdlog::async_overflow_policy::overrun_oldest);
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  logger->set_level(spdlog::level::from_str(cfg.level));
  logger->flush_on(spdlog::level::info);
  spdlog::register_logger(logger);
  return logger;
}

LogLevel rt_level(const std::string& level) {
  if (level == "trace") return LogLevel::Trace;
  if (level == "debug") return LogLevel::Debug;
  if (level == "info") return LogLevel::Info;
  if (level == "warn") return LogLevel::Warn;
  if (level == "error") return LogLevel::Error;
  return LogLevel::Off;
}

void log_stages(spdlog::logger& log, const Stages& stages) {
  for (const auto& s : stages.present) log.info("stage present: {}", s);
  for (const auto& s : stages.absent) log.warn("stage absent: {}", s);
}

}  // namespace terraind::daemon

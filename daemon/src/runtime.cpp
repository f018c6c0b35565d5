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

void write_record(spdlog::logger& log, LogRecord& record) {
  record.text.back() = '\0';
  spdlog::level::level_enum level = spdlog::level::info;
  switch (record.level) {
    case LogLevel::Trace: level = spdlog::level::trace; break;
    case LogLevel::Debug: level = spdlog::level::debug; break;
    case LogLevel::Info: level = spdlog::level::info; break;
    case LogLevel::Warn: level = spdlog::level::warn; break;
    case LogLevel::Error: level = spdlog::level::err; break;
    case LogLevel::Off: level = spdlog::level::off; break;
  }
  log.log(level, "{}", record.text.data());
}

void log_stages(spdlog::logger& log, const Stages& stages) {
  for (const auto& s : stages.present) log.info("stage present: {}", s);
  for (const auto& s : stages.absent) log.warn("stage absent: {}", s);
}

}  // namespace terraind::daemon

#include "core/log.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <mutex>
#include <string>

namespace semap::log {
namespace {

Level thresholdFromEnvironment() {
  const char* value = std::getenv("SEMAP_LOG_LEVEL");
  const std::string_view level = value != nullptr ? value : "info";
  if (level == "debug") return Level::Debug;
  if (level == "warn") return Level::Warn;
  if (level == "error") return Level::Error;
  return Level::Info;
}

const char* name(Level level) {
  switch (level) {
    case Level::Debug:
      return "debug";
    case Level::Info:
      return "info";
    case Level::Warn:
      return "warn";
    case Level::Error:
      return "error";
  }
  return "?";
}

}  // namespace

bool enabled(Level level) {
  static const Level threshold = thresholdFromEnvironment();
  return level >= threshold;
}

void write(Level level, std::string_view component, std::string_view message) {
  if (!enabled(level)) return;
  using Clock = std::chrono::system_clock;
  const auto now = Clock::now();
  const std::time_t seconds = Clock::to_time_t(now);
  const auto millis =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &utc);
  static std::mutex mutex;
  std::lock_guard lock(mutex);
  std::fprintf(stderr, "%s.%03dZ %-5s [%.*s] %.*s\n", stamp, static_cast<int>(millis), name(level),
               static_cast<int>(component.size()), component.data(),
               static_cast<int>(message.size()), message.data());
}

}  // namespace semap::log

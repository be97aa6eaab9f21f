// Minimal structured logging to stderr: one line per event, "time level [component] message".
// Thread-safe. Levels below the threshold (SEMAP_LOG_LEVEL=debug|info|warn|error, default
// info) are dropped.
#pragma once

#include <string_view>

namespace semap::log {

enum class Level { Debug = 0, Info = 1, Warn = 2, Error = 3 };

void write(Level level, std::string_view component, std::string_view message);
bool enabled(Level level);

inline void debug(std::string_view component, std::string_view message) {
  write(Level::Debug, component, message);
}
inline void info(std::string_view component, std::string_view message) {
  write(Level::Info, component, message);
}
inline void warn(std::string_view component, std::string_view message) {
  write(Level::Warn, component, message);
}
inline void error(std::string_view component, std::string_view message) {
  write(Level::Error, component, message);
}

}  // namespace semap::log

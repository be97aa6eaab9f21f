#include "core/paths.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

namespace semap {

std::filesystem::path sharedDataDir() {
  if (const char* env = std::getenv("SEMAP_SHARED_DIR"); env != nullptr && *env != '\0') return env;
  return std::filesystem::path(SEMAP_SOURCE_DIR) / ".." / "shared";
}

std::filesystem::path cacheDir(const std::filesystem::path& given) {
  auto environment = [](const char* name) {
    const char* value = std::getenv(name);
    return std::string(value != nullptr ? value : "");
  };
  if (!given.empty()) return given;
  if (const std::string dir = environment("SEMAP_CACHE_DIR"); !dir.empty()) return dir;
  if (const std::string dir = environment("XDG_CACHE_HOME"); !dir.empty())
    return std::filesystem::path(dir) / "semap";
  if (const std::string home = environment("HOME"); !home.empty())
    return std::filesystem::path(home) / ".cache" / "semap";
  return {};
}

std::vector<std::filesystem::path> modelSearchPath() {
  std::vector<std::filesystem::path> path;
  if (const char* env = std::getenv("SEMAP_MODEL_PATH"); env != nullptr) {
    std::stringstream entries(env);
    for (std::string entry; std::getline(entries, entry, ':');)
      if (!entry.empty()) path.emplace_back(entry);
  }
  path.push_back(std::filesystem::path(SEMAP_SOURCE_DIR) / "models");
  path.push_back(sharedDataDir() / "models");
  return path;
}

std::string indexedFrameName(int index) {
  char name[16];
  std::snprintf(name, sizeof name, "%06d", index);
  return name;
}

bool isPlainName(std::string_view name) {
  if (name.empty() || name.size() > 64 || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.';
  });
}

}  // namespace semap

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

// The API's paths, built here only (docs/architecture.md §10): the routes match them and the
// sessions' descriptions link their files with them.
#pragma once

#include <string>
#include <string_view>

namespace semap::service {

inline constexpr std::string_view kSessionsPath = "/api/v1/sessions";
inline constexpr std::string_view kModelsPath = "/api/v1/models";
inline constexpr std::string_view kLivePath = "/api/v1/live";  // a WebSocket: net/live_session.h

// /api/v1/sessions/{id}
inline std::string sessionPath(std::string_view id) {
  return std::string(kSessionsPath) + "/" + std::string(id);
}

// /api/v1/sessions/{id}/{file}, e.g. map.ply or keyframes/3/image
inline std::string sessionFilePath(std::string_view id, std::string_view file) {
  return sessionPath(id) + "/" + std::string(file);
}

}  // namespace semap::service

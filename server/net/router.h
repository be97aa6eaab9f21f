// Maps requests to replies: the health check, the API (grown by the server work), and the
// viewer's static files. Pure: no sockets, no threads; safe to call from any thread.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>

#include "net/http_types.h"

namespace semap::net {

struct RouterOptions {
  // Built viewer files (web/dist). Empty or missing: "/" serves a short page saying how to
  // build the viewer, and other static paths are 404.
  std::filesystem::path web_root;
};

class Router {
 public:
  // `health` returns the body of GET /healthz: at least {"status": "ok"|..., ...}. A status
  // other than "ok" is answered with 503, so load balancers see an unusable server.
  using HealthFn = std::function<nlohmann::json()>;

  Router(RouterOptions options, HealthFn health);

  HttpReply handle(const HttpRequest& request) const;

 private:
  HttpReply serveStatic(const HttpRequest& request, std::string_view path) const;

  RouterOptions options_;
  std::filesystem::path canonical_root_;  // empty when there is no viewer build
  HealthFn health_;
};

// The Content-Type for a file name, by extension ("application/octet-stream" if unknown).
std::string_view mimeType(const std::filesystem::path& file);

}  // namespace semap::net

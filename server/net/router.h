// Maps requests to replies: the health check, the API (grown by the server work), and the
// viewer's static files. Pure: no sockets, no threads; safe to call from any thread.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "net/http_types.h"

namespace semap::service {
class SessionManager;
class MapRelay;
}  // namespace semap::service

namespace semap::net {

struct RouterOptions {  // not JSON: wiring, made from ServeOptions
  // Built viewer files (web/dist). Empty or missing: "/" serves a short page saying how to
  // build the viewer, and other static paths are 404.
  std::filesystem::path web_root;
  // The session API (docs/architecture.md §10); null: every /api/ route is 404.
  service::SessionManager* sessions = nullptr;
  // Required on every API route and the stream when set: "Authorization: Bearer <token>", or
  // "?token=<token>" (browsers cannot set headers on a WebSocket or a download link).
  std::string token;
  // WebSocket subscribers per session; more are refused with 503.
  size_t max_subscribers = 256;
  // Without a token, a browser's WebSocket is accepted only from a page of this server (its
  // Origin names the Host it connects to) or from these origins ("https://example.org"; "*"
  // for any). Clients that send no Origin (scripts, not browsers) are not affected.
  std::vector<std::string> allowed_origins;
};

class Router {
 public:
  // `health` returns the body of GET /healthz: at least {"status": "ok"|..., ...}. A status
  // other than "ok" is answered with 503, so load balancers see an unusable server.
  using HealthFn = std::function<nlohmann::json()>;

  Router(RouterOptions options, HealthFn health);

  HttpReply handle(const HttpRequest& request) const;

  // Uploads (POST /api/v1/sessions) arrive in three steps, so that the body goes to a file:
  // isUpload() after the header; checkUpload() answers a request refused before its body
  // (bad token, a Content-Length over the limit); uploadFile() names where the body goes;
  // finishUpload() creates the session from it.
  bool isUpload(const HttpRequest& request) const;
  std::optional<HttpReply> checkUpload(const HttpRequest& request, uint64_t max_bytes) const;
  std::filesystem::path uploadFile() const;
  HttpReply finishUpload(const HttpRequest& request, const std::filesystem::path& body) const;

  // A WebSocket upgrade to GET /api/v1/sessions/{id}/stream (semap's protocol),
  // .../foxglove (foxglove.websocket.v1) or /api/v1/live (a camera that streams in): the
  // session's relay (the live one is made by its first message) and the protocol, or neither
  // and the reply that refuses it.
  enum class StreamProtocol { kSemap, kFoxglove, kLive };
  struct StreamTarget {
    std::shared_ptr<service::MapRelay> relay;
    StreamProtocol protocol = StreamProtocol::kSemap;
    service::SessionManager* live = nullptr;  // kLive's
    bool accepted() const { return relay != nullptr || live != nullptr; }
  };
  StreamTarget streamTarget(const HttpRequest& request, HttpReply* refusal) const;

 private:
  HttpReply handleApi(const HttpRequest& request, std::string_view path,
                      std::string_view query) const;
  HttpReply metrics() const;
  std::optional<HttpReply> checkToken(const HttpRequest& request) const;
  bool originAllowed(const HttpRequest& request) const;
  HttpReply serveStatic(const HttpRequest& request, std::string_view path) const;

  RouterOptions options_;
  std::filesystem::path canonical_root_;  // empty when there is no viewer build
  HealthFn health_;
};

// The Content-Type for a file name, by extension ("application/octet-stream" if unknown).
std::string_view mimeType(const std::filesystem::path& file);

}  // namespace semap::net

// The session API of the Router (docs/architecture.md §10): sessions, their files, uploads, the
// stream upgrade, and /metrics.
#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "foxglove/ws_protocol.h"
#include "net/router.h"
#include "net/upload_parameters.h"
#include "net/url.h"
#include "net/websocket_session.h"
#include "service/api_paths.h"
#include "service/map_relay.h"
#include "service/session_manager.h"

namespace semap::net {
namespace {

using service::kModelsPath;
using service::kSessionsPath;

// The HTTP status of a refusal of the service.
int httpStatus(service::RefusalKind kind) {
  switch (kind) {
    case service::RefusalKind::BadInput:
      return 400;
    case service::RefusalKind::NotFound:
      return 404;
    case service::RefusalKind::Conflict:
      return 409;
    case service::RefusalKind::Busy:
      return 503;
    case service::RefusalKind::OutOfSpace:
      return 507;
  }
  return 500;
}

// Whether a WebSocket upgrade lists `subprotocol` in Sec-WebSocket-Protocol.
bool offersSubprotocol(const HttpRequest& request, std::string_view subprotocol) {
  std::string_view offered = request.header("Sec-WebSocket-Protocol").value_or("");
  while (!offered.empty()) {
    const size_t comma = offered.find(',');
    std::string_view one = offered.substr(0, comma);
    while (!one.empty() && one.front() == ' ') one.remove_prefix(1);
    while (!one.empty() && one.back() == ' ') one.remove_suffix(1);
    if (one == subprotocol) return true;
    offered = comma == std::string_view::npos ? "" : offered.substr(comma + 1);
  }
  return false;
}

HttpReply refusalReply(const service::Refusal& refusal) {
  return HttpReply::error(httpStatus(refusal.kind()), refusal.code(), refusal.what());
}

HttpReply methodNotAllowed(std::string_view allow) {
  HttpReply reply = HttpReply::error(405, "method_not_allowed", "allowed: " + std::string(allow));
  reply.headers.emplace_back("Allow", std::string(allow));
  return reply;
}

// The query string as decoded key/value pairs; nullopt for a malformed escape. A '+' is a
// space in a query (HTML forms).
std::optional<std::map<std::string, std::string>> parseQuery(std::string_view query) {
  std::map<std::string, std::string> out;
  while (!query.empty()) {
    const size_t amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    if (pair.empty()) continue;
    const size_t eq = pair.find('=');
    std::string key(pair.substr(0, eq));
    std::string value(eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1));
    std::replace(key.begin(), key.end(), '+', ' ');
    std::replace(value.begin(), value.end(), '+', ' ');
    const auto k = percentDecode(key), v = percentDecode(value);
    if (!k || !v) return std::nullopt;
    out[*k] = *v;
  }
  return out;
}

// The session id and what follows it in /api/v1/sessions/{id}/{rest}; nullopt if the path
// is not under a session.
struct SessionPath {
  std::string id;
  std::string rest;  // decoded; empty for the session itself
};
std::optional<SessionPath> sessionPath(std::string_view path) {
  if (!path.starts_with(kSessionsPath) || path.size() <= kSessionsPath.size() + 1 ||
      path[kSessionsPath.size()] != '/')
    return std::nullopt;
  std::string_view tail = path.substr(kSessionsPath.size() + 1);
  const size_t slash = tail.find('/');
  const auto id = percentDecode(tail.substr(0, slash));
  if (!id || id->empty()) return std::nullopt;
  SessionPath out{*id, ""};
  if (slash != std::string_view::npos) {
    const auto rest = percentDecode(tail.substr(slash + 1));
    if (!rest) return std::nullopt;
    out.rest = *rest;
  }
  return out;
}

std::string contentTypeOf(const std::string& name) {
  if (name.ends_with(".ply") || name.ends_with(".drc")) return "application/octet-stream";
  if (name.ends_with(".txt")) return "text/plain; charset=utf-8";
  if (name.ends_with(".json")) return "application/json";
  if (name.ends_with("/image")) return "image/jpeg";
  if (name.ends_with("/segmentation")) return "image/png";
  if (name.ends_with(".avi")) return "video/x-msvideo";
  return "application/octet-stream";
}

}  // namespace

std::optional<HttpReply> Router::checkToken(const HttpRequest& request) const {
  if (options_.token.empty()) return std::nullopt;
  if (const auto auth = request.header("Authorization");
      auth && *auth == "Bearer " + options_.token)
    return std::nullopt;
  const auto query = parseQuery(splitTarget(request.target).query);
  if (query && query->contains("token") && query->at("token") == options_.token)
    return std::nullopt;
  HttpReply reply = HttpReply::error(401, "unauthorized", "a valid token is required");
  reply.headers.emplace_back("WWW-Authenticate", "Bearer");
  return reply;
}

bool Router::originAllowed(const HttpRequest& request) const {
  const auto origin = request.header("Origin");
  if (!options_.token.empty() || !origin) return true;
  for (const std::string& allowed : options_.allowed_origins)
    if (allowed == "*" || allowed == *origin) return true;
  // A page of this server: the origin's host[:port] is the Host the browser connected to.
  std::string_view host = *origin;
  for (std::string_view scheme : {"http://", "https://"})
    if (host.starts_with(scheme)) host.remove_prefix(scheme.size());
  const auto expected = request.header("Host");
  if (!expected || host.size() != expected->size()) return false;
  return std::equal(
      host.begin(), host.end(), expected->begin(),
      [](unsigned char a, unsigned char b) { return std::tolower(a) == std::tolower(b); });
}

bool Router::isUpload(const HttpRequest& request) const {
  return options_.sessions != nullptr && request.method == "POST" &&
         splitTarget(request.target).path == kSessionsPath;
}

std::optional<HttpReply> Router::checkUpload(const HttpRequest& request, uint64_t max_bytes) const {
  if (auto refusal = checkToken(request)) return refusal;
  const std::string type(request.header("Content-Type").value_or(""));
  if (!type.empty() && !type.starts_with("video/") && !type.starts_with("application/octet-stream"))
    return HttpReply::error(
        415, "unsupported_media_type",
        "send the video itself as the body (video/* or application/octet-stream), "
        "not " +
            type);
  if (const auto length = request.header("Content-Length")) {
    uint64_t bytes = 0;
    try {
      bytes = std::stoull(std::string(*length));
    } catch (const std::exception&) {
      return HttpReply::error(400, "bad_request", "Content-Length is not a number");
    }
    if (bytes > max_bytes)
      return HttpReply::error(
          413, "body_too_large",
          "the upload is larger than the limit of " + std::to_string(max_bytes) + " bytes");
    try {
      options_.sessions->makeRoom(bytes);
    } catch (const service::Refusal& e) {
      return refusalReply(e);
    }
  }
  if (!parseQuery(splitTarget(request.target).query))
    return HttpReply::error(400, "bad_query", "the query string has a malformed escape");
  return std::nullopt;
}

std::filesystem::path Router::uploadFile() const { return options_.sessions->newUploadFile(); }

HttpReply Router::finishUpload(const HttpRequest& request,
                               const std::filesystem::path& body) const {
  std::map<std::string, std::string> parameters =
      parseQuery(splitTarget(request.target).query).value_or(std::map<std::string, std::string>{});
  parameters.erase("token");
  // Parameters may come as headers too: X-Semap-Name, X-Semap-Calibration, ...
  for (const char* name : kUploadParameters) {
    std::string header = std::string("X-Semap-") + name;
    std::replace(header.begin(), header.end(), '_', '-');
    if (const auto value = request.header(header); value && !parameters.contains(name))
      parameters[name] = std::string(*value);
  }
  service::UploadRequest upload;
  try {
    upload = parseUploadParameters(parameters);
  } catch (const BadUploadParameter& e) {
    std::error_code ec;
    std::filesystem::remove(body, ec);
    return HttpReply::error(400, e.code, e.what());
  }
  try {
    const nlohmann::json session = options_.sessions->createFromUpload(body, upload);
    HttpReply reply = HttpReply::json(201, session);
    reply.headers.emplace_back("Location", service::sessionPath(session["id"].get<std::string>()));
    return reply;
  } catch (const service::Refusal& e) {
    return refusalReply(e);
  }
}

Router::StreamTarget Router::streamTarget(const HttpRequest& request, HttpReply* refusal) const {
  const SplitTarget target = splitTarget(request.target);
  const std::optional<SessionPath> session = sessionPath(target.path);
  const bool live = target.path == service::kLivePath;
  if (options_.sessions == nullptr ||
      (!live && (!session || (session->rest != "stream" && session->rest != "foxglove")))) {
    *refusal = HttpReply::error(
        404, "not_found",
        "WebSocket only at /api/v1/sessions/{id}/stream, .../foxglove or /api/v1/live");
    return {};
  }
  const StreamProtocol protocol = live                          ? StreamProtocol::kLive
                                  : session->rest == "foxglove" ? StreamProtocol::kFoxglove
                                                                : StreamProtocol::kSemap;
  if (protocol == StreamProtocol::kFoxglove &&
      !offersSubprotocol(request, foxglove::kSubprotocol)) {
    *refusal = HttpReply::error(
        400, "bad_request",
        "a Foxglove client asks for the subprotocol " + std::string(foxglove::kSubprotocol));
    return {};
  }
  if (auto r = checkToken(request)) {
    *refusal = *r;
    return {};
  }
  if (!originAllowed(request)) {
    *refusal = HttpReply::error(
        403, "forbidden_origin",
        "a page from " + std::string(request.header("Origin").value_or("")) +
            " may not open this stream (serve with --token, or --allow-origin for that site)");
    return {};
  }
  if (live) return {nullptr, protocol, options_.sessions};
  std::shared_ptr<service::MapRelay> relay = options_.sessions->relay(session->id);
  if (!relay) {
    *refusal = HttpReply::error(404, "not_found", "no session " + session->id);
  } else if (relay->subscribers() >= options_.max_subscribers) {
    *refusal = HttpReply::error(503, "too_many_subscribers",
                                "session " + session->id + " has " +
                                    std::to_string(options_.max_subscribers) + " subscribers");
    relay.reset();
  }
  return {std::move(relay), protocol};
}

HttpReply Router::handleApi(const HttpRequest& request, std::string_view path,
                            std::string_view /*query*/) const {
  if (options_.sessions == nullptr)
    return HttpReply::error(404, "not_found", "no such API route: " + std::string(path));
  if (auto refusal = checkToken(request)) return *refusal;
  service::SessionManager& sessions = *options_.sessions;
  const bool get = request.method == "GET" || request.method == "HEAD";
  try {
    if (path == kModelsPath) {
      if (!get) return methodNotAllowed("GET, HEAD");
      return HttpReply::json(200, sessions.models());
    }
    if (path == kSessionsPath) {
      if (!get) return methodNotAllowed("GET, HEAD, POST");
      nlohmann::json list = nlohmann::json::array();
      for (nlohmann::json& s : sessions.list()) list.push_back(std::move(s));
      return HttpReply::json(200, {{"sessions", list}});
    }
    const std::optional<SessionPath> session = sessionPath(path);
    if (!session)
      return HttpReply::error(404, "not_found", "no such API route: " + std::string(path));
    if (session->rest.empty()) {
      if (request.method == "DELETE") {
        if (!sessions.remove(session->id))
          return HttpReply::error(404, "not_found", "no session " + session->id);
        return HttpReply::json(200, {{"deleted", session->id}});
      }
      if (!get) return methodNotAllowed("GET, HEAD, DELETE");
      const auto status = sessions.status(session->id);
      if (!status) return HttpReply::error(404, "not_found", "no session " + session->id);
      return HttpReply::json(200, *status);
    }
    if (session->rest == "resume") {
      if (request.method != "POST") return methodNotAllowed("POST");
      return HttpReply::json(202, sessions.resume(session->id));
    }
    if (session->rest == "stream")
      return HttpReply::error(426, "upgrade_required", "the stream is a WebSocket");
    if (!get) return methodNotAllowed("GET, HEAD");
    if (!sessions.status(session->id))
      return HttpReply::error(404, "not_found", "no session " + session->id);
    const auto file = sessions.file(session->id, session->rest);
    if (!file)
      return HttpReply::error(
          404, "not_found",
          "session " + session->id + " has no file '" + session->rest + "' (yet)");
    HttpReply reply;
    reply.content_type = contentTypeOf(session->rest);
    reply.file = *file;
    reply.headers.emplace_back("Cache-Control", "no-cache");
    const std::string download = std::filesystem::path(session->rest).filename().string();
    if (download.find('.') != std::string::npos)
      reply.headers.emplace_back("Content-Disposition",
                                 "attachment; filename=\"" + session->id + "-" + download + "\"");
    return reply;
  } catch (const service::Refusal& e) {
    return refusalReply(e);
  }
}

HttpReply Router::metrics() const {
  std::string out;
  if (options_.sessions != nullptr) {
    out += "# HELP semap_sessions Sessions in the catalog by state.\n# TYPE semap_sessions gauge\n";
    for (const auto& [state, count] : options_.sessions->countByState())
      out += "semap_sessions{state=\"" + state + "\"} " + std::to_string(count) + "\n";
    out +=
        "# HELP semap_subscribers WebSocket subscribers of all sessions.\n"
        "# TYPE semap_subscribers gauge\n";
    out += "semap_subscribers " + std::to_string(options_.sessions->subscribers()) + "\n";
    out +=
        "# HELP semap_streams_in_memory Session streams held in memory (running or watched).\n"
        "# TYPE semap_streams_in_memory gauge\n";
    out += "semap_streams_in_memory " + std::to_string(options_.sessions->relaysInMemory()) + "\n";
  }
  const StreamCounters& stream = streamCounters();
  const std::pair<const char*, uint64_t> counters[] = {
      {"semap_stream_subscribers_total", stream.subscribers},
      {"semap_stream_messages_total", stream.messages},
      {"semap_stream_messages_coalesced_total", stream.coalesced},
      {"semap_stream_subscribers_dropped_total", stream.dropped_slow}};
  for (const auto& [name, value] : counters)
    out += std::string("# TYPE ") + name + " counter\n" + name + " " + std::to_string(value) + "\n";
  HttpReply reply;
  reply.content_type = "text/plain; version=0.0.4; charset=utf-8";
  reply.body = out;
  return reply;
}

}  // namespace semap::net

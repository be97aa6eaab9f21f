// The server's own request and reply types: what routes see and return. Free of Beast, so
// routing is testable without sockets; http_server.cpp converts to and from Beast messages.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace semap::net {

struct CaseInsensitiveLess {
  bool operator()(std::string_view a, std::string_view b) const;
  using is_transparent = void;
};

struct HttpRequest {
  std::string method;  // "GET", "HEAD", ...
  std::string target;  // as sent: path and query, still percent-encoded
  std::map<std::string, std::string, CaseInsensitiveLess> headers;

  std::optional<std::string_view> header(std::string_view name) const;
};

struct HttpReply {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;                                          // used when `file` is empty
  std::filesystem::path file;                                // streamed from disk when set
  std::vector<std::pair<std::string, std::string>> headers;  // extra response headers

  static HttpReply json(int status, const nlohmann::json& value);
  // The API's error shape: {"error": {"code": code, "message": message}}.
  static HttpReply error(int status, std::string_view code, std::string_view message);
};

}  // namespace semap::net

// Every option of `semap serve` in one struct: what --print-options writes and --options
// reads, so that a deployment's configuration is one file (flags given too override it).
#pragma once

#include <cstddef>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "net/http_server.h"
#include "service/session_manager.h"

namespace semap::app {

struct ServeOptions {
  net::ServerOptions server;
  service::ManagerOptions sessions;
  std::string web_dir;           // the viewer build; empty = $SEMAP_WEB_DIR, installed, or web/dist
  std::string token;             // empty = $SEMAP_TOKEN, else none; not saved: a secret
  size_t max_subscribers = 256;  // WebSocket subscribers per session
  std::vector<std::string> allowed_origins;  // pages that may open the stream without a token

  ServeOptions();  // the command's defaults: data/, the demo, worker limits

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("server", self.server);
    visit("sessions", self.sessions);
    visit("web_dir", self.web_dir);
    visit("max_subscribers", self.max_subscribers);
    visit("allowed_origins", self.allowed_origins);
  }
  // Each part's own checks (net::ServerOptions, service::ManagerOptions); throws
  // std::invalid_argument naming the field.
  void validate() const;

  nlohmann::json toJson() const;
  // Options saved by toJson, or any part of them (missing keys keep the defaults), checked;
  // throws std::invalid_argument naming the key.
  static ServeOptions fromJson(const nlohmann::json& json);
  // The same from a file; throws std::runtime_error naming the file and the problem.
  static ServeOptions fromFile(const std::filesystem::path& file);
};

}  // namespace semap::app

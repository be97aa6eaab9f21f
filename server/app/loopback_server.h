// A real semap server on loopback inside this process, for the benchmarks that measure it
// through its own protocol (`bench serve`, `bench live`): the session manager (workers are this
// executable), the router and the HTTP server on a free port, without per-client limits (every
// client of a benchmark is on loopback).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/version.h"
#include "net/http_server.h"
#include "net/router.h"
#include "service/session_manager.h"

namespace semap::app {

class LoopbackServer {
 public:
  explicit LoopbackServer(const std::filesystem::path& data_dir)
      : sessions_(managerOptions(data_dir), kVersion),
        router_({.sessions = &sessions_},
                [] {
                  return nlohmann::json{{"status", "ok"}};
                }),
        server_({.host = "127.0.0.1",
                 .port = 0,
                 .client_limits = {.max_connections_per_client = 0, .requests_per_second = 0}},
                router_) {
    server_.start();
  }
  ~LoopbackServer() { server_.stop(); }
  LoopbackServer(const LoopbackServer&) = delete;
  LoopbackServer& operator=(const LoopbackServer&) = delete;

  uint16_t port() const { return server_.port(); }
  service::SessionManager& sessions() { return sessions_; }
  std::filesystem::path sessionDir(const std::string& id) const {
    return data_dir_ / "sessions" / id;
  }

 private:
  service::ManagerOptions managerOptions(const std::filesystem::path& data_dir) {
    data_dir_ = data_dir;
    service::ManagerOptions m;
    m.data_dir = data_dir;
    m.executable = std::filesystem::read_symlink("/proc/self/exe");
    return m;
  }

  std::filesystem::path data_dir_;
  service::SessionManager sessions_;
  net::Router router_;
  net::HttpServer server_;
};

}  // namespace semap::app

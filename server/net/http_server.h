// The HTTP server: Boost.Beast, asynchronous, one strand per connection, a pool of I/O
// threads. It owns sockets and timeouts; what to answer is the Router's job.
//
// Usage:
//   net::HttpServer server({.host = "127.0.0.1", .port = 8080}, router);
//   server.start();      // binds; server.port() is the real port (useful with port 0)
//   server.wait();       // until stop(), or SIGINT/SIGTERM when handle_signals is set
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "net/client_limits.h"

namespace semap::net {

class Router;

struct ServerOptions {
  std::string host = "127.0.0.1";          // address to listen on; "0.0.0.0" for every interface
  uint16_t port = 8080;                    // 0 = any free port (see HttpServer::port)
  int io_threads = 2;                      // threads running the I/O loop
  uint32_t max_header_bytes = 16 * 1024;   // larger request headers get 431
  uint64_t max_body_bytes = 1024 * 1024;   // bodies of non-upload requests
  uint64_t max_upload_bytes = 4ull << 30;  // a video upload (POST /api/v1/sessions)
  double idle_timeout_s = 60;              // a connection silent this long is closed
  int max_connections = 1024;              // open connections (WebSockets included); more get 503
  ClientLimitOptions client_limits;        // per client address: connections, API request rate
  // Reverse proxies (networks, "10.0.0.0/8") whose Forwarded / X-Forwarded-For headers name
  // the client for the limits and the logs (net/forwarded.h); empty = every peer is a client.
  std::vector<std::string> trusted_proxies;
  bool handle_signals = false;  // stop on SIGINT / SIGTERM; not saved: `serve` sets it

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("host", self.host);
    visit("port", self.port);
    visit("io_threads", self.io_threads);
    visit("max_header_bytes", self.max_header_bytes);
    visit("max_body_bytes", self.max_body_bytes);
    visit("max_upload_bytes", self.max_upload_bytes);
    visit("idle_timeout_s", self.idle_timeout_s);
    visit("max_connections", self.max_connections);
    visit("client_limits", self.client_limits);
    visit("trusted_proxies", self.trusted_proxies);
  }
  void validate() const;  // throws std::invalid_argument naming the bad field
};

class HttpServer {
 public:
  HttpServer(ServerOptions options, const Router& router);
  ~HttpServer();  // stops and joins
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and starts accepting on the I/O threads. Throws with the address on failure
  // ("cannot listen on 127.0.0.1:8080: Address already in use").
  void start();
  uint16_t port() const;
  // Blocks until the server has stopped.
  void wait();
  // Thread-safe; returns at once.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace semap::net

// Limits per client address, so that one client cannot take the server from the others: its
// open connections (WebSockets included) and the rate of its API requests, a token bucket that
// allows bursts (a page load, a script listing sessions) but not a sustained flood.
// Thread-safe. Clients are forgotten once they have no connection and a full bucket.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

namespace semap::net {

struct ClientLimitOptions {
  // A browser opens about six connections and one WebSocket per session it watches; scripts
  // and benchmarks on one machine need more. 0 = no limit.
  int max_connections_per_client = 128;
  // Sustained API requests per second per client; 0 = no limit. The viewer makes about one
  // per second while a session runs.
  double requests_per_second = 20;
  // Requests a client may make at once after a quiet spell.
  double request_burst = 200;

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("max_connections_per_client", self.max_connections_per_client);
    visit("requests_per_second", self.requests_per_second);
    visit("request_burst", self.request_burst);
  }
  void validate() const;  // throws std::invalid_argument naming the bad field
};

class ClientLimits : public std::enable_shared_from_this<ClientLimits> {
 public:
  using Clock = std::chrono::steady_clock;

  static std::shared_ptr<ClientLimits> create(ClientLimitOptions options);

  // Counts a connection of `address` until the returned handle is destroyed; null when the
  // client already has its maximum.
  std::shared_ptr<void> openConnection(const std::string& address);
  // Takes one request token: 0 when the request may go ahead, else the seconds until the
  // client's next token (what Retry-After says).
  double admitRequest(const std::string& address, Clock::time_point now = Clock::now());

  size_t trackedClients() const;
  const ClientLimitOptions& options() const { return options_; }

 private:
  explicit ClientLimits(ClientLimitOptions options) : options_(options) {}

  struct Client {
    int connections = 0;
    double tokens = 0;
    Clock::time_point refilled;
  };
  // The client's entry with its bucket refilled up to `now`. Caller holds mutex_.
  Client& refill(const std::string& address, Clock::time_point now);
  // Drops the entry if it has no connection and its bucket is full again. Caller holds mutex_.
  void forgetIfIdle(const std::string& address, Clock::time_point now);
  void sweep(Clock::time_point now);  // forgetIfIdle over every client; caller holds mutex_
  void closeConnection(const std::string& address);

  const ClientLimitOptions options_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, Client> clients_;
  int opened_since_sweep_ = 0;
};

}  // namespace semap::net

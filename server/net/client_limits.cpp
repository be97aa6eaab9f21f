#include "net/client_limits.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace semap::net {

void ClientLimitOptions::validate() const {
  if (max_connections_per_client < 0)
    throw std::invalid_argument("server: max_connections_per_client must not be negative");
  if (!(requests_per_second >= 0) || !std::isfinite(requests_per_second))
    throw std::invalid_argument("server: requests_per_second must be a number >= 0");
  if (requests_per_second > 0 && !(request_burst >= 1))
    throw std::invalid_argument("server: request_burst must be at least 1");
}

std::shared_ptr<ClientLimits> ClientLimits::create(ClientLimitOptions options) {
  options.validate();
  return std::shared_ptr<ClientLimits>(new ClientLimits(options));
}

ClientLimits::Client& ClientLimits::refill(const std::string& address, Clock::time_point now) {
  auto [it, added] = clients_.try_emplace(address);
  Client& c = it->second;
  if (added) {
    c.tokens = options_.request_burst;
  } else {
    const double seconds = std::chrono::duration<double>(now - c.refilled).count();
    c.tokens = std::min(options_.request_burst,
                        c.tokens + std::max(seconds, 0.0) * options_.requests_per_second);
  }
  c.refilled = now;
  return c;
}

void ClientLimits::forgetIfIdle(const std::string& address, Clock::time_point now) {
  const auto it = clients_.find(address);
  if (it == clients_.end() || it->second.connections > 0) return;
  const Client& c = it->second;
  const double seconds = std::chrono::duration<double>(now - c.refilled).count();
  const bool full = options_.requests_per_second <= 0 ||
                    c.tokens + seconds * options_.requests_per_second >= options_.request_burst;
  if (full) clients_.erase(it);
}

void ClientLimits::sweep(Clock::time_point now) {
  std::vector<std::string> idle;
  for (const auto& [address, client] : clients_)
    if (client.connections == 0) idle.push_back(address);
  for (const std::string& address : idle) forgetIfIdle(address, now);
}

std::shared_ptr<void> ClientLimits::openConnection(const std::string& address) {
  std::lock_guard lock(mutex_);
  const Clock::time_point now = Clock::now();
  // Clients that left with a bucket not yet full are forgotten by a sweep now and then, so
  // that the table holds the recently active clients only.
  constexpr int kConnectionsPerSweep = 256;
  if (++opened_since_sweep_ >= kConnectionsPerSweep) {
    opened_since_sweep_ = 0;
    sweep(now);
  }
  Client& c = refill(address, now);
  if (options_.max_connections_per_client > 0 &&
      c.connections >= options_.max_connections_per_client)
    return nullptr;
  ++c.connections;
  // The handle keeps this object alive: connections can outlive the server that made them.
  // It points at this object only so that it is not null (null means refused).
  return std::shared_ptr<void>(
      this, [self = shared_from_this(), address](void*) { self->closeConnection(address); });
}

void ClientLimits::closeConnection(const std::string& address) {
  std::lock_guard lock(mutex_);
  const auto it = clients_.find(address);
  if (it == clients_.end()) return;
  --it->second.connections;
  forgetIfIdle(address, Clock::now());
}

double ClientLimits::admitRequest(const std::string& address, Clock::time_point now) {
  if (options_.requests_per_second <= 0) return 0;
  std::lock_guard lock(mutex_);
  Client& c = refill(address, now);
  if (c.tokens >= 1) {
    c.tokens -= 1;
    return 0;
  }
  return (1 - c.tokens) / options_.requests_per_second;
}

size_t ClientLimits::trackedClients() const {
  std::lock_guard lock(mutex_);
  return clients_.size();
}

}  // namespace semap::net

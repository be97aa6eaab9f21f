// One WebSocket subscriber of a session's stream (docs/architecture.md §9): on accept it subscribes
// to the session's relay, which sends the current map and then every delta; messages wait in a
// SendQueue (bounded in bytes, superseded ones coalesced) for the one write Beast allows at a
// time. A subscriber whose queue overflows is closed with the reason; so is one that sends
// anything but a ClientMessage.
#pragma once

#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/http.hpp>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>

#include "service/map_relay.h"

namespace semap::net {

struct WebSocketOptions {                 // not JSON: fixed limits
  size_t max_queue_bytes = 64u << 20;     // per subscriber; a few seconds of a busy map
  size_t max_client_message = 64u << 10;  // clients send only small control messages
};

// Totals over every subscriber since the server started (for /metrics and benchmarks).
struct StreamCounters {
  std::atomic<uint64_t> subscribers{0};   // accepted
  std::atomic<uint64_t> messages{0};      // written to subscribers
  std::atomic<uint64_t> coalesced{0};     // superseded while waiting, so never sent
  std::atomic<uint64_t> dropped_slow{0};  // subscribers closed for falling too far behind
};
StreamCounters& streamCounters();

// A message a subscriber sent, if it is a ClientMessage: a binary frame that parses as one.
std::optional<proto::ClientMessage> parseClientMessage(bool binary, std::string_view bytes);

// Takes over an upgraded connection; keeps itself alive while it has work.
void startWebSocket(boost::asio::ip::tcp::socket socket,
                    boost::beast::http::request<boost::beast::http::empty_body> upgrade,
                    std::shared_ptr<service::MapRelay> relay, WebSocketOptions options,
                    std::shared_ptr<void> connection_slot = nullptr);

}  // namespace semap::net

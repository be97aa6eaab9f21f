// One WebSocket subscriber of a session's stream (DESIGN.md §9): on accept it subscribes to
// the session's relay, which sends the current map and then every delta; messages wait in a
// SendQueue (bounded in bytes, superseded ones coalesced) for the one write Beast allows at a
// time. A subscriber whose queue overflows is closed with the reason; so is one that sends
// anything but a ClientMessage.
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/http.hpp>
#include <memory>

#include "service/map_relay.h"

namespace semap::net {

struct WebSocketOptions {
  size_t max_queue_bytes = 64u << 20;     // per subscriber; a few seconds of a busy map
  size_t max_client_message = 64u << 10;  // clients send only small control messages
};

// Takes over an upgraded connection; keeps itself alive while it has work.
void startWebSocket(boost::asio::ip::tcp::socket socket,
                    boost::beast::http::request<boost::beast::http::empty_body> upgrade,
                    std::shared_ptr<service::MapRelay> relay, WebSocketOptions options,
                    std::shared_ptr<void> connection_slot = nullptr);

}  // namespace semap::net

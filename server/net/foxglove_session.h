// One Foxglove client of a session (docs/architecture.md §9): a WebSocket speaking
// foxglove.websocket.v1 at /api/v1/sessions/{id}/foxglove. On accept it sends serverInfo and
// the advertisement of every channel (foxglove/channels.h), then subscribes to the session's
// relay and translates each message (foxglove/translator.h). A subscription first gets its
// channel's current state, then every new message; messages wait in a SendQueue (bounded,
// superseded ones coalesced), and a client whose queue overflows is closed with the reason.
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/http.hpp>
#include <memory>

#include "net/websocket_session.h"
#include "service/map_relay.h"

namespace semap::net {

// Takes over an upgraded connection; keeps itself alive while it has work.
void startFoxgloveWebSocket(boost::asio::ip::tcp::socket socket,
                            boost::beast::http::request<boost::beast::http::empty_body> upgrade,
                            std::shared_ptr<service::MapRelay> relay, WebSocketOptions options,
                            std::shared_ptr<void> connection_slot = nullptr);

}  // namespace semap::net

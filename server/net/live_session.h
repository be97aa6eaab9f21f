// A live camera's connection (docs/architecture.md §10): a WebSocket at GET /api/v1/live. The
// client's first message is a LiveStart; the server starts a live session (its own worker)
// and from then on the connection is a subscriber of that session's stream, as a viewer's
// would be (Hello first, with the session id). LiveFrames go on to the worker (newest first
// when it is behind: see service/worker_input.h); a LiveEnd, or the connection's end, ends the
// input, and the session maps what it got and finishes. A refused start is answered with an
// Error message and the connection closed.
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/http.hpp>
#include <memory>

#include "net/websocket_session.h"

namespace semap::service {
class SessionManager;
}

namespace semap::net {

// Frames are large: a JPEG of a few hundred kilobytes, a raw 1920x1080 RGBA frame 8 MB.
inline constexpr size_t kMaxLiveMessage = 16u << 20;

void startLiveWebSocket(boost::asio::ip::tcp::socket socket,
                        boost::beast::http::request<boost::beast::http::empty_body> upgrade,
                        service::SessionManager& sessions, WebSocketOptions options,
                        std::shared_ptr<void> connection_slot = nullptr);

}  // namespace semap::net

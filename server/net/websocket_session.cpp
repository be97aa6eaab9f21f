#include "net/websocket_session.h"

#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <string>

#include "net/queued_websocket.h"

namespace semap::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

// semap's own stream: the relay's messages as they are (binary protobuf); a client may send
// only ClientMessages.
class WebSocketSession : public QueuedWebSocket<WebSocketSession> {
 public:
  WebSocketSession(tcp::socket socket, std::shared_ptr<service::MapRelay> relay,
                   WebSocketOptions options, std::shared_ptr<void> slot)
      : QueuedWebSocket(std::move(socket), std::move(relay), options, std::move(slot), "stream") {}

  void start(http::request<http::empty_body> upgrade) { accept(std::move(upgrade)); }

 private:
  friend class QueuedWebSocket<WebSocketSession>;

  void onAccept() {
    relay_->subscribe(shared_from_this());
    read();
  }

  void onRead(beast::error_code ec, size_t) {
    if (ec) return finish();
    // The only message a client may send is a ClientMessage (a subscription is implied by
    // the URL, so it changes nothing yet); anything else ends the connection.
    const std::string bytes = beast::buffers_to_string(incoming_.data());
    incoming_.consume(incoming_.size());
    if (!parseClientMessage(ws_.got_binary(), bytes))
      return closeWith(websocket::close_code::policy_error, "not a semap ClientMessage");
    read();
  }
};

}  // namespace

std::optional<proto::ClientMessage> parseClientMessage(bool binary, std::string_view bytes) {
  proto::ClientMessage message;
  if (!binary || !message.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return std::nullopt;
  return message;
}

StreamCounters& streamCounters() {
  static StreamCounters counters;
  return counters;
}

void startWebSocket(tcp::socket socket, http::request<http::empty_body> upgrade,
                    std::shared_ptr<service::MapRelay> relay, WebSocketOptions options,
                    std::shared_ptr<void> connection_slot) {
  std::make_shared<WebSocketSession>(std::move(socket), std::move(relay), options,
                                     std::move(connection_slot))
      ->start(std::move(upgrade));
}

}  // namespace semap::net

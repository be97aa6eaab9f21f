#include "net/websocket_session.h"

#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <string>

#include "core/log.h"
#include "core/version.h"

namespace semap::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

class WebSocketSession : public service::Subscriber,
                         public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(tcp::socket socket, std::shared_ptr<service::MapRelay> relay,
                   WebSocketOptions options, std::shared_ptr<void> slot)
      : ws_(std::move(socket)),
        relay_(std::move(relay)),
        options_(options),
        queue_(options.max_queue_bytes),
        slot_(std::move(slot)) {}
  ~WebSocketSession() override { streamCounters().coalesced += queue_.coalesced(); }

  void start(http::request<http::empty_body> upgrade) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& response) {
      response.set(http::field::server, std::string("semap/") + kVersion);
    }));
    ws_.read_message_max(options_.max_client_message);
    ws_.binary(true);
    ws_.async_accept(upgrade,
                     beast::bind_front_handler(&WebSocketSession::onAccept, shared_from_this()));
  }

  // Any thread (the relay's caller): onto the connection's strand.
  void send(service::Bytes message, const std::string& key) override {
    asio::post(ws_.get_executor(), [self = shared_from_this(), message = std::move(message), key] {
      self->enqueue(std::move(message), key);
    });
  }

 private:
  void onAccept(beast::error_code ec) {
    if (ec) return;
    ++streamCounters().subscribers;
    relay_->subscribe(shared_from_this());
    read();
  }

  void read() {
    ws_.async_read(incoming_,
                   beast::bind_front_handler(&WebSocketSession::onRead, shared_from_this()));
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

  void enqueue(service::Bytes message, const std::string& key) {
    if (closing_) return;
    if (!queue_.push(std::move(message), key)) {
      ++streamCounters().dropped_slow;
      return closeWith(
          websocket::close_code::policy_error,
          "too slow: more than " + std::to_string(options_.max_queue_bytes >> 20) + " MiB waiting");
    }
    if (!writing_) writeNext();
  }

  void writeNext() {
    current_ = queue_.pop();
    if (!current_) {
      writing_ = false;
      if (closing_) doClose();
      return;
    }
    writing_ = true;
    ws_.async_write(asio::buffer(*current_),
                    [self = shared_from_this()](beast::error_code ec, size_t) {
                      if (ec) return self->finish();
                      ++streamCounters().messages;
                      self->writeNext();
                    });
  }

  void closeWith(websocket::close_code code, std::string reason) {
    if (closing_) return;
    closing_ = true;
    close_reason_ = websocket::close_reason(code, reason);
    log::warn("stream", "closing a subscriber: " + reason);
    while (queue_.pop()) {
    }
    if (!writing_) doClose();
  }

  void doClose() {
    ws_.async_close(close_reason_,
                    [self = shared_from_this()](beast::error_code) { self->finish(); });
  }

  void finish() { relay_->unsubscribe(this); }

  websocket::stream<beast::tcp_stream> ws_;
  std::shared_ptr<service::MapRelay> relay_;
  WebSocketOptions options_;
  service::SendQueue queue_;
  service::Bytes current_;
  beast::flat_buffer incoming_;
  bool writing_ = false;
  bool closing_ = false;
  websocket::close_reason close_reason_;
  std::shared_ptr<void> slot_;  // counts this connection against the server's limit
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

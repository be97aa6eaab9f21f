// What both WebSocket endpoints share (docs/architecture.md §9): a subscriber of a session's
// relay on one connection's strand, whose outgoing messages wait for the one write Beast
// allows at a time. Binary messages wait in a SendQueue (bounded in bytes, superseded ones
// coalesced); text messages (a protocol's JSON ops) wait in a list that goes first. A
// connection whose queue overflows is closed with the reason, and one that ends leaves the
// relay. `Derived` (CRTP) reads the client's messages and says what to send; its callbacks
// keep it alive through shared_from_this().
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <memory>
#include <string>

#include "core/log.h"
#include "core/version.h"
#include "net/websocket_session.h"
#include "service/map_relay.h"
#include "service/send_queue.h"

namespace semap::net {

template <class Derived>
class QueuedWebSocket : public service::Subscriber, public std::enable_shared_from_this<Derived> {
 public:
  ~QueuedWebSocket() override { streamCounters().coalesced += queue_.coalesced(); }

 protected:
  using Stream = boost::beast::websocket::stream<boost::beast::tcp_stream>;
  using CloseCode = boost::beast::websocket::close_code;

  QueuedWebSocket(boost::asio::ip::tcp::socket socket, std::shared_ptr<service::MapRelay> relay,
                  WebSocketOptions options, std::shared_ptr<void> slot, const char* log_topic)
      : ws_(std::move(socket)),
        relay_(std::move(relay)),
        options_(options),
        queue_(options.max_queue_bytes),
        slot_(std::move(slot)),
        log_topic_(log_topic) {}

  // Accepts the upgrade with semap's Server header (and `subprotocol`, when not empty), then
  // calls Derived::onAccept.
  void accept(boost::beast::http::request<boost::beast::http::empty_body> upgrade,
              std::string subprotocol = "") {
    namespace websocket = boost::beast::websocket;
    ws_.set_option(websocket::stream_base::timeout::suggested(boost::beast::role_type::server));
    ws_.set_option(
        websocket::stream_base::decorator([subprotocol](websocket::response_type& response) {
          response.set(boost::beast::http::field::server, std::string("semap/") + kVersion);
          if (!subprotocol.empty())
            response.set(boost::beast::http::field::sec_websocket_protocol, subprotocol);
        }));
    ws_.read_message_max(options_.max_client_message);
    ws_.async_accept(upgrade, [self = this->shared_from_this()](boost::beast::error_code ec) {
      if (ec) return;
      ++streamCounters().subscribers;
      self->onAccept();
    });
  }

 public:
  // Any thread (the relay's caller): onto the connection's strand, into the queue. The
  // Foxglove endpoint translates instead.
  void send(service::Bytes message, const std::string& key) override {
    boost::asio::post(ws_.get_executor(),
                      [self = this->shared_from_this(), message = std::move(message), key] {
                        self->sendBinary(std::move(message), key);
                      });
  }

 protected:
  // The client's next message, to Derived::onRead(error, bytes) with it in incoming_.
  void read() {
    ws_.async_read(incoming_, [self = this->shared_from_this()](boost::beast::error_code ec,
                                                                size_t n) { self->onRead(ec, n); });
  }

  void sendBinary(service::Bytes message, const std::string& key) {
    if (closing_) return;
    if (!queue_.push(std::move(message), key)) {
      ++streamCounters().dropped_slow;
      return closeWith(
          CloseCode::policy_error,
          "too slow: more than " + std::to_string(options_.max_queue_bytes >> 20) + " MiB waiting");
    }
    if (!writing_) writeNext();
  }

  void sendText(std::string text) {
    if (closing_) return;
    text_.push_back(std::move(text));
    if (!writing_) writeNext();
  }

  void closeWith(CloseCode code, std::string reason) {
    if (closing_) return;
    closing_ = true;
    close_reason_ = boost::beast::websocket::close_reason(code, reason);
    log::warn(log_topic_, "closing a subscriber: " + reason);
    while (queue_.pop()) {
    }
    text_.clear();
    if (!writing_) doClose();
  }

  // Closes once what waits has been written (a last message that explains the close).
  void closeWhenSent(CloseCode code, std::string reason) {
    if (closing_) return;
    closing_ = true;
    close_reason_ = boost::beast::websocket::close_reason(code, reason);
    if (!writing_) writeNext();
  }

  // The connection has ended: leave the relay (the last reference then goes).
  void finish() {
    if (relay_) relay_->unsubscribe(this);
  }

  bool closing() const { return closing_; }

  Stream ws_;
  std::shared_ptr<service::MapRelay> relay_;
  WebSocketOptions options_;
  boost::beast::flat_buffer incoming_;

 private:
  void writeNext() {
    if (!text_.empty()) {
      current_ = std::make_shared<const std::string>(std::move(text_.front()));
      text_.pop_front();
      ws_.text(true);
    } else {
      current_ = queue_.pop();
      ws_.binary(true);
    }
    if (!current_) {
      writing_ = false;
      if (closing_) doClose();
      return;
    }
    writing_ = true;
    ws_.async_write(boost::asio::buffer(*current_),
                    [self = this->shared_from_this()](boost::beast::error_code ec, size_t) {
                      if (ec) return self->finish();
                      ++streamCounters().messages;
                      self->writeNext();
                    });
  }

  void doClose() {
    ws_.async_close(close_reason_, [self = this->shared_from_this()](boost::beast::error_code) {
      self->finish();
    });
  }

  service::SendQueue queue_;
  std::deque<std::string> text_;
  service::Bytes current_;
  bool writing_ = false;
  bool closing_ = false;
  boost::beast::websocket::close_reason close_reason_;
  std::shared_ptr<void> slot_;  // counts this connection against the server's limit
  const char* log_topic_;
};

}  // namespace semap::net

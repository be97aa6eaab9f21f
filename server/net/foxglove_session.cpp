#include "net/foxglove_session.h"

#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <map>
#include <string>

#include "core/log.h"
#include "core/version.h"
#include "foxglove/mcap_recorder.h"
#include "foxglove/translator.h"
#include "foxglove/ws_protocol.h"
#include "service/send_queue.h"

namespace semap::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

class FoxgloveSession : public service::Subscriber,
                        public std::enable_shared_from_this<FoxgloveSession> {
 public:
  FoxgloveSession(tcp::socket socket, std::shared_ptr<service::MapRelay> relay,
                  WebSocketOptions options, std::shared_ptr<void> slot)
      : ws_(std::move(socket)),
        relay_(std::move(relay)),
        options_(options),
        queue_(options.max_queue_bytes),
        slot_(std::move(slot)) {}
  ~FoxgloveSession() override { streamCounters().coalesced += queue_.coalesced(); }

  void start(http::request<http::empty_body> upgrade) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& response) {
      response.set(http::field::server, std::string("semap/") + kVersion);
      response.set(http::field::sec_websocket_protocol, std::string(foxglove::kSubprotocol));
    }));
    ws_.read_message_max(options_.max_client_message);
    ws_.async_accept(upgrade,
                     beast::bind_front_handler(&FoxgloveSession::onAccept, shared_from_this()));
  }

  // Any thread (the relay's caller): onto the connection's strand.
  void send(service::Bytes message, const std::string& /*key*/) override {
    asio::post(ws_.get_executor(), [self = shared_from_this(), message = std::move(message)] {
      self->onStreamMessage(*message);
    });
  }

 private:
  void onAccept(beast::error_code ec) {
    if (ec) return;
    ++streamCounters().subscribers;
    sendText(foxglove::serverInfo(std::string("semap ") + kVersion, relay_->sessionId()));
    sendText(foxglove::advertise());
    relay_->subscribe(shared_from_this());
    read();
  }

  void onStreamMessage(const std::string& bytes) {
    if (closing_) return;
    proto::ServerMessage message;
    if (!message.ParseFromString(bytes)) return;  // the relay's own serialisation: never
    try {
      for (const foxglove::Message& m : translator_.translate(message, foxglove::nowNs()))
        deliver(m);
    } catch (const std::exception& e) {
      log::warn("foxglove", std::string("a stream message not translated: ") + e.what());
    }
  }

  // A message to every subscription of its channel.
  void deliver(const foxglove::Message& m) {
    for (const auto& [id, channel] : subscriptions_) {
      if (channel != m.channel) continue;
      // What a newer message of the same channel (and chunk) supersedes while it waits.
      const std::string key = std::to_string(id) + "/" + std::to_string(m.key);
      enqueue(std::make_shared<const std::string>(foxglove::messageData(id, m.time_ns, m.payload)),
              key);
    }
  }

  void read() {
    ws_.async_read(incoming_,
                   beast::bind_front_handler(&FoxgloveSession::onRead, shared_from_this()));
  }

  void onRead(beast::error_code ec, size_t) {
    if (ec) return finish();
    const std::string text = beast::buffers_to_string(incoming_.data());
    incoming_.consume(incoming_.size());
    if (ws_.got_binary()) {
      // Client publishing is not among the advertised capabilities.
      sendText(foxglove::statusMessage(foxglove::StatusLevel::kError,
                                       "semap only publishes: binary client messages are refused"));
      return read();
    }
    try {
      apply(foxglove::parseClientOp(text));
    } catch (const std::invalid_argument& e) {
      sendText(foxglove::statusMessage(foxglove::StatusLevel::kError,
                                       std::string("not understood: ") + e.what()));
    }
    read();
  }

  void apply(const foxglove::ClientOp& op) {
    if (op.op == "subscribe") {
      for (const auto& [id, channel] : op.subscribe) {
        if (!subscriptions_.emplace(id, channel).second) {
          sendText(foxglove::statusMessage(foxglove::StatusLevel::kError,
                                           "subscription " + std::to_string(id) + " exists"));
          continue;
        }
        for (const foxglove::Message& m : translator_.current())
          if (m.channel == channel)
            enqueue(std::make_shared<const std::string>(
                        foxglove::messageData(id, m.time_ns, m.payload)),
                    std::to_string(id) + "/" + std::to_string(m.key));
      }
    } else if (op.op == "unsubscribe") {
      for (const uint32_t id : op.unsubscribe) subscriptions_.erase(id);
    } else {
      sendText(foxglove::statusMessage(foxglove::StatusLevel::kWarning,
                                       "semap does not support \"" + op.op + "\""));
    }
  }

  void sendText(std::string text) {
    if (closing_) return;
    text_.push_back(std::move(text));
    if (!writing_) writeNext();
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

  // Text (the protocol's JSON ops) goes first: a status may explain what follows.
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
    log::warn("foxglove", "closing a client: " + reason);
    while (queue_.pop()) {
    }
    text_.clear();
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
  foxglove::Translator translator_;
  std::map<uint32_t, foxglove::Channel> subscriptions_;  // by subscription id
  std::deque<std::string> text_;
  service::SendQueue queue_;
  service::Bytes current_;
  beast::flat_buffer incoming_;
  bool writing_ = false;
  bool closing_ = false;
  websocket::close_reason close_reason_;
  std::shared_ptr<void> slot_;  // counts this connection against the server's limit
};

}  // namespace

void startFoxgloveWebSocket(tcp::socket socket, http::request<http::empty_body> upgrade,
                            std::shared_ptr<service::MapRelay> relay, WebSocketOptions options,
                            std::shared_ptr<void> connection_slot) {
  std::make_shared<FoxgloveSession>(std::move(socket), std::move(relay), options,
                                    std::move(connection_slot))
      ->start(std::move(upgrade));
}

}  // namespace semap::net

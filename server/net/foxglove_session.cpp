#include "net/foxglove_session.h"

#include <boost/asio/post.hpp>
#include <map>
#include <string>

#include "foxglove/clock.h"
#include "foxglove/translator.h"
#include "foxglove/ws_protocol.h"
#include "net/queued_websocket.h"

namespace semap::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

class FoxgloveSession : public QueuedWebSocket<FoxgloveSession> {
 public:
  FoxgloveSession(tcp::socket socket, std::shared_ptr<service::MapRelay> relay,
                  WebSocketOptions options, std::shared_ptr<void> slot)
      : QueuedWebSocket(std::move(socket), std::move(relay), options, std::move(slot), "foxglove") {
  }

  void start(http::request<http::empty_body> upgrade) {
    accept(std::move(upgrade), std::string(foxglove::kSubprotocol));
  }

  // Any thread (the relay's caller): onto the connection's strand.
  void send(service::Bytes message, const std::string& /*key*/) override {
    asio::post(ws_.get_executor(), [self = shared_from_this(), message = std::move(message)] {
      self->onStreamMessage(*message);
    });
  }

 private:
  friend class QueuedWebSocket<FoxgloveSession>;

  void onAccept() {
    sendText(foxglove::serverInfo(std::string("semap ") + kVersion, relay_->sessionId()));
    sendText(foxglove::advertise());
    relay_->subscribe(shared_from_this());
    read();
  }

  void onStreamMessage(const std::string& bytes) {
    if (closing()) return;
    proto::ServerMessage message;
    if (!message.ParseFromString(bytes)) return;  // the relay's own serialisation: never
    try {
      for (const foxglove::Message& m : translator_.translate(message, foxglove::nowNs()))
        for (const auto& [id, channel] : subscriptions_)
          if (channel == m.channel) sendTo(id, m);
    } catch (const std::exception& e) {
      log::warn("foxglove", std::string("a stream message not translated: ") + e.what());
    }
  }

  // A message to one subscription; a newer message of the same channel (and chunk) supersedes
  // it while it waits.
  void sendTo(uint32_t subscription, const foxglove::Message& m) {
    sendBinary(std::make_shared<const std::string>(
                   foxglove::messageData(subscription, m.time_ns, m.payload)),
               std::to_string(subscription) + "/" + std::to_string(m.key));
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

  // A subscription starts with its channel's current state.
  void apply(const foxglove::ClientOp& op) {
    if (op.op == "subscribe") {
      for (const auto& [id, channel] : op.subscribe) {
        if (!subscriptions_.emplace(id, channel).second) {
          sendText(foxglove::statusMessage(foxglove::StatusLevel::kError,
                                           "subscription " + std::to_string(id) + " exists"));
          continue;
        }
        for (const foxglove::Message& m : translator_.current())
          if (m.channel == channel) sendTo(id, m);
      }
    } else if (op.op == "unsubscribe") {
      for (const uint32_t id : op.unsubscribe) subscriptions_.erase(id);
    } else {
      sendText(foxglove::statusMessage(foxglove::StatusLevel::kWarning,
                                       "semap does not support \"" + op.op + "\""));
    }
  }

  foxglove::Translator translator_;
  std::map<uint32_t, foxglove::Channel> subscriptions_;  // by subscription id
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

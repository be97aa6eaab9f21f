#include "net/live_session.h"

#include <boost/asio/post.hpp>
#include <map>
#include <string>

#include "net/queued_websocket.h"
#include "net/upload_parameters.h"
#include "service/session_manager.h"

namespace semap::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

// The LiveStart's session parameters, checked for form as an upload's are.
service::LiveRequest liveRequest(const proto::LiveStart& start) {
  std::map<std::string, std::string> parameters;
  for (const auto& [key, value] :
       {std::pair{"name", start.name()}, std::pair{"calibration", start.calibration()},
        std::pair{"model", start.model()}, std::pair{"classes", start.classes()},
        std::pair{"crf", start.crf()}})
    if (!value.empty()) parameters[key] = value;
  service::LiveRequest request;
  request.session = parseUploadParameters(parameters);
  request.width = static_cast<int>(std::min<uint32_t>(start.width(), 1u << 20));
  request.height = static_cast<int>(std::min<uint32_t>(start.height(), 1u << 20));
  request.fps = start.fps();
  return request;
}

class LiveWebSocket : public QueuedWebSocket<LiveWebSocket> {
 public:
  LiveWebSocket(tcp::socket socket, service::SessionManager& sessions, WebSocketOptions options,
                std::shared_ptr<void> slot)
      : QueuedWebSocket(std::move(socket), nullptr, options, std::move(slot), "live"),
        sessions_(sessions) {}

  ~LiveWebSocket() override {
    if (input_) input_->end();
  }

  void start(http::request<http::empty_body> upgrade) { accept(std::move(upgrade)); }

 private:
  friend class QueuedWebSocket<LiveWebSocket>;

  void onAccept() { read(); }

  void onRead(beast::error_code ec, size_t) {
    if (ec) return ended();
    const std::string bytes = beast::buffers_to_string(incoming_.data());
    incoming_.consume(incoming_.size());
    const std::optional<proto::ClientMessage> message = parseClientMessage(ws_.got_binary(), bytes);
    if (!message)
      return closeWith(websocket::close_code::policy_error, "not a semap ClientMessage");
    if (!input_) {
      if (!message->has_live_start())
        return refuse("bad_live_start", "the first message must be a LiveStart");
      if (!startSession(message->live_start())) return;
    } else if (message->has_live_frame() || message->has_live_end()) {
      input_->send(*message);
      if (message->has_live_end()) input_->end();
    }
    read();
  }

  bool startSession(const proto::LiveStart& start) {
    try {
      service::LiveSession session = sessions_.startLive(liveRequest(start));
      relay_ = std::move(session.relay);
      input_ = std::move(session.input);
      relay_->subscribe(shared_from_this());
      return true;
    } catch (const BadUploadParameter& e) {
      refuse(e.code, e.what());
    } catch (const service::Refusal& e) {
      refuse(e.code(), e.what());
    }
    return false;
  }

  // Answers with an Error message, then closes.
  void refuse(const std::string& code, const std::string& why) {
    proto::ServerMessage m;
    m.mutable_error()->set_code(code);
    m.mutable_error()->set_message(why);
    sendBinary(std::make_shared<const std::string>(m.SerializeAsString()), "");
    // A close reason holds 123 bytes: the whole reason is in the Error message.
    closeWhenSent(websocket::close_code::policy_error, code);
  }

  // The connection is over, however it ended: the camera's input ends with it.
  void ended() {
    if (input_) input_->end();
    finish();
  }

  service::SessionManager& sessions_;
  std::shared_ptr<service::WorkerInput> input_;
};

}  // namespace

void startLiveWebSocket(tcp::socket socket, http::request<http::empty_body> upgrade,
                        service::SessionManager& sessions, WebSocketOptions options,
                        std::shared_ptr<void> connection_slot) {
  options.max_client_message = kMaxLiveMessage;
  std::make_shared<LiveWebSocket>(std::move(socket), sessions, options, std::move(connection_slot))
      ->start(std::move(upgrade));
}

}  // namespace semap::net

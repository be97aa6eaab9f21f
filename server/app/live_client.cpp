#include "app/live_client.h"

#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <deque>
#include <thread>

#include "core/media.h"
#include "core/version.h"
#include "service/api_paths.h"

namespace semap::app {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

double unixSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

nlohmann::json serverLatencies(const proto::SessionStatus& status) {
  nlohmann::json out = nlohmann::json::object();
  for (const proto::StageLatency& l : status.latencies())
    out[l.stage()] = {
        {"median_ms", l.median_ms()}, {"p95_ms", l.p95_ms()}, {"samples", l.samples()}};
  return out;
}

ServerAddress ServerAddress::parse(const std::string& url) {
  const std::string scheme = "http://";
  if (!url.starts_with(scheme))
    throw std::invalid_argument("server '" + url + "': give http://HOST[:PORT][/PREFIX]" +
                                (url.starts_with("https://") ? " (TLS is the proxy's job)" : ""));
  std::string rest = url.substr(scheme.size());
  ServerAddress a;
  const size_t slash = rest.find('/');
  if (slash != std::string::npos) {
    a.prefix = rest.substr(slash);
    while (!a.prefix.empty() && a.prefix.back() == '/') a.prefix.pop_back();
    rest = rest.substr(0, slash);
  }
  const size_t colon = rest.rfind(':');
  a.host = rest.substr(0, colon);
  if (colon != std::string::npos) a.port = rest.substr(colon + 1);
  if (a.host.empty() || a.port.empty())
    throw std::invalid_argument("server '" + url + "': no host or port");
  return a;
}

// The WebSocket and the thread that runs its I/O; every operation on the stream runs there.
struct LiveClient::Connection {
  asio::io_context io;
  websocket::stream<beast::tcp_stream> ws{io};
  beast::flat_buffer incoming;
  std::deque<std::pair<std::shared_ptr<const std::string>, bool>> writes;  // bytes, is a frame
  bool writing = false;
  std::atomic<uint64_t> dropped{0};  // frames pushed out while waiting to be written
  std::thread thread;

  // Frames waiting to be written at most; a slow network pushes out the oldest.
  static constexpr size_t kMaxWaitingFrames = 4;

  void readNext(LiveClient& client) {
    ws.async_read(incoming, [this, &client](beast::error_code error, size_t) {
      if (error) return client.onClosed(error);
      proto::ServerMessage m;
      if (m.ParseFromString(beast::buffers_to_string(incoming.data()))) client.onMessage(m);
      incoming.consume(incoming.size());
      readNext(client);
    });
  }

  // On the I/O thread.
  void queue(std::shared_ptr<const std::string> bytes, bool is_frame) {
    if (is_frame) {
      size_t frames = 0;
      for (const auto& w : writes) frames += w.second;
      // The first entry may be the one being written: never that one.
      if (frames >= kMaxWaitingFrames)
        for (auto it = writes.begin() + (writing ? 1 : 0); it != writes.end(); ++it)
          if (it->second) {
            writes.erase(it);
            ++dropped;
            break;
          }
    }
    writes.emplace_back(std::move(bytes), is_frame);
    if (!writing) writeNext();
  }

  void writeNext() {
    if (writes.empty()) {
      writing = false;
      return;
    }
    writing = true;
    ws.async_write(asio::buffer(*writes.front().first), [this](beast::error_code error, size_t) {
      writes.pop_front();
      if (error) {
        writes.clear();
        writing = false;
        return;
      }
      writeNext();
    });
  }
};

LiveClient::LiveClient(LiveClientOptions options)
    : options_(std::move(options)), connection_(std::make_unique<Connection>()) {
  Connection& c = *connection_;
  tcp::resolver resolver(c.io);
  beast::get_lowest_layer(c.ws).connect(
      resolver.resolve(options_.server.host, options_.server.port));
  c.ws.set_option(websocket::stream_base::decorator([this](websocket::request_type& request) {
    request.set(beast::http::field::user_agent, std::string("semap-live/") + kVersion);
    if (!options_.token.empty())
      request.set(beast::http::field::authorization, "Bearer " + options_.token);
  }));
  c.ws.read_message_max(64u << 20);
  websocket::response_type response;
  beast::error_code ec;
  c.ws.handshake(response, options_.server.host + ":" + options_.server.port,
                 options_.server.prefix + std::string(service::kLivePath), ec);
  if (ec)
    throw std::runtime_error("the server refused the live stream (" + ec.message() + ", HTTP " +
                             std::to_string(response.result_int()) + ")");
  c.ws.binary(true);
  proto::ClientMessage start;
  *start.mutable_live_start() = options_.start;
  c.ws.write(asio::buffer(start.SerializeAsString()));
  c.readNext(*this);
  c.thread = std::thread([&c] { c.io.run(); });
}

LiveClient::~LiveClient() {
  Connection& c = *connection_;
  asio::post(c.io, [&c] { beast::get_lowest_layer(c.ws).close(); });
  c.thread.join();
}

bool LiveClient::send(const cv::Mat& bgr, double capture_s) {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return false;
  }
  std::vector<uchar> jpeg;
  media::encodeImage(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality});
  proto::ClientMessage m;
  proto::LiveFrame& frame = *m.mutable_live_frame();
  frame.set_capture_s(capture_s);
  frame.set_jpeg(jpeg.data(), jpeg.size());
  {
    std::lock_guard lock(mutex_);
    frame.set_sequence(sequence_++);
    ++report_.frames_sent;
  }
  auto bytes = std::make_shared<const std::string>(m.SerializeAsString());
  Connection& c = *connection_;
  asio::post(c.io, [&c, bytes] { c.queue(bytes, true); });
  return true;
}

LiveReport LiveClient::finish(double timeout_s) {
  proto::ClientMessage end;
  end.mutable_live_end();
  auto bytes = std::make_shared<const std::string>(end.SerializeAsString());
  Connection& c = *connection_;
  asio::post(c.io, [&c, bytes] { c.queue(bytes, false); });
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
    const auto state = report_.status.state();
    return closed_ || state == proto::SessionStatus::DONE ||
           state == proto::SessionStatus::FAILED || state == proto::SessionStatus::INTERRUPTED;
  });
  if (!closed_ && report_.status.state() != proto::SessionStatus::DONE &&
      report_.status.state() != proto::SessionStatus::FAILED && report_.error.empty())
    report_.error = "the session did not finish within " + std::to_string(timeout_s) + " s";
  LiveReport out = report_;
  out.frames_dropped_here = c.dropped;
  return out;
}

LiveReport LiveClient::report() const {
  std::lock_guard lock(mutex_);
  LiveReport out = report_;
  out.frames_dropped_here = connection_->dropped;
  return out;
}

void LiveClient::onClosed(beast::error_code error) {
  std::lock_guard lock(mutex_);
  closed_ = true;
  if (report_.error.empty() && error != websocket::error::closed &&
      report_.status.state() != proto::SessionStatus::DONE)
    report_.error = "the connection ended: " + error.message();
  changed_.notify_all();
}

void LiveClient::onMessage(const proto::ServerMessage& m) {
  const double now = unixSeconds();
  std::lock_guard lock(mutex_);
  if (m.has_hello()) report_.session_id = m.hello().session_id();
  // A frame counts once, when it first has a pose (the initialiser tracks the frames it
  // collected again once it has a map).
  if (m.has_tracked() && m.tracked().has_pose() &&
      tracked_.insert(m.tracked().frame_index()).second) {
    ++report_.frames_tracked;
    report_.pose.add((now - m.tracked().t_s()) * 1000.0);
  }
  if (m.has_chunk()) {
    const double ms = (now - m.chunk().t_s()) * 1000.0;
    if (keyframes_seen_.insert(m.chunk().keyframe_id()).second) report_.keyframe.add(ms);
    if (m.chunk().provisional())
      ++report_.provisional_chunks;
    else
      report_.fused.add(ms);
  }
  if (m.has_status()) report_.status = m.status();
  if (m.has_error()) report_.error = m.error().code() + ": " + m.error().message();
  changed_.notify_all();
}

}  // namespace semap::app

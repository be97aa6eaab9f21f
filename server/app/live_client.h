// The client side of live mapping (docs/architecture.md §10), for `semap live` and `semap bench
// live`: a WebSocket to a server's /api/v1/live that sends a LiveStart, then JPEG frames with
// their capture times, and reads the session's stream on an I/O thread of its own. Latencies
// are measured on this client's clock alone: the server echoes each frame's capture time in
// its TrackedFrame and each keyframe's in its chunks (the first, which may be provisional, and
// the fused one). Thread-safe.
#pragma once

#include <boost/system/error_code.hpp>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <set>
#include <string>

#include "core/latency.h"
#include "semap.pb.h"

namespace semap::app {

// http://host:port[/prefix] (the prefix when semap runs behind a proxy under a path).
struct ServerAddress {
  std::string host, port = "8080", prefix;
  static ServerAddress parse(const std::string& url);  // throws std::invalid_argument
};

struct LiveClientOptions {  // not JSON: one command's flags
  ServerAddress server;
  std::string token;  // bearer token, when the server has one
  proto::LiveStart start;
  int jpeg_quality = 95;  // SLAM at low resolution suffers from compression
};

struct LiveReport {
  std::string session_id;
  uint64_t frames_sent = 0;
  uint64_t frames_tracked = 0;           // with a pose
  uint64_t frames_dropped_here = 0;      // never sent: the network was slower than the camera
  uint64_t provisional_chunks = 0;       // of keyframes still refined (replaced later)
  LatencySamples pose, keyframe, fused;  // from capture, milliseconds
  proto::SessionStatus status;           // the server's latest
  std::string error;                     // an Error message or a broken connection
};

class LiveClient {
 public:
  // Connects and sends the LiveStart; throws std::runtime_error when the server cannot be
  // reached or refuses the upgrade.
  explicit LiveClient(LiveClientOptions options);
  ~LiveClient();
  LiveClient(const LiveClient&) = delete;
  LiveClient& operator=(const LiveClient&) = delete;

  // Sends a BGR frame captured at `capture_s` (Unix seconds on this machine). False once the
  // connection has ended.
  bool send(const cv::Mat& bgr, double capture_s);
  // Sends LiveEnd and waits until the session is done or failed (or `timeout_s` passes).
  LiveReport finish(double timeout_s);
  LiveReport report() const;

 private:
  struct Connection;
  void onMessage(const proto::ServerMessage& message);  // the I/O thread
  void onClosed(boost::system::error_code error);       // the I/O thread

  LiveClientOptions options_;
  std::unique_ptr<Connection> connection_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  LiveReport report_;
  std::set<uint32_t> keyframes_seen_;
  std::set<uint64_t> tracked_;  // frame indices with a pose
  uint64_t sequence_ = 0;
  bool closed_ = false;
};

// Unix seconds now.
double unixSeconds();

// The status's latencies from capture as the server estimates them:
// {"pose": {"median_ms", "p95_ms", "samples"}, "keyframe": {...}, "fused": {...}}.
nlohmann::json serverLatencies(const proto::SessionStatus& status);

}  // namespace semap::app

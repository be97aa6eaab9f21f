// The link between a worker and the server (docs/architecture.md §3): a stream of protobuf
// ServerMessages over a local socket, each framed as a 4-byte little-endian length and the
// serialised message. The same messages go on to the viewer, one per WebSocket frame.
#pragma once

#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>

#include "semap.pb.h"

namespace semap::stream {

// Larger frames are refused: a worker's largest message is one keyframe's chunk (tens of
// thousands of points, well under a megabyte at ~4 bytes per point), so this is a corrupt length.
inline constexpr uint32_t kMaxFrameBytes = 64u << 20;

// Blocking writes to a socket it does not own; thread-safe (the semantic thread sends
// map deltas, the reading thread sends progress).
class FrameWriter {
 public:
  explicit FrameWriter(int fd) : fd_(fd) {}
  // False once the other end has gone (the server closed or died); later calls do nothing.
  bool write(const proto::ServerMessage& message);

 private:
  int fd_;
  std::mutex mutex_;
  bool broken_ = false;
};

// Splits received bytes into frames, however they were cut by the socket.
class FrameReader {
 public:
  // Throws std::runtime_error for a frame longer than kMaxFrameBytes.
  void feed(std::string_view bytes);
  // The next complete frame's payload, if one is there.
  std::optional<std::string> next();
  size_t buffered() const { return buffer_.size() - offset_; }

 private:
  std::string buffer_;
  size_t offset_ = 0;
};

std::string frame(std::string_view payload);

}  // namespace semap::stream

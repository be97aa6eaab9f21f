// A live camera as a frame source (docs/architecture.md §3): the worker of a live session reads
// the client's LiveFrames from its socket to the server (stream/frame_channel.h framing,
// ClientMessages), decodes them, records every one into a video (so the session can be
// resumed or re-run from a file), and hands the newest to SLAM. Frames that arrive while
// `queue` are already waiting push out the oldest, which is counted as dropped: the tracker
// always works on a recent frame and nothing queues without bound. The input ends with a
// LiveEnd, with the socket's end (the client went away), or with a stop request.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/bounded_queue.h"
#include "core/media.h"
#include "semap.pb.h"
#include "slam/frame_source.h"
#include "stream/live_clock.h"

namespace semap::stream {

struct LiveSourceOptions {  // not JSON: the worker makes it from the job
  cv::Size size;            // every frame's; others are refused (counted, with a warning)
  double fps = 15;          // the recording's nominal rate
  // The frames as they arrived, as an MJPEG video (OpenCV's own writer, always there), and
  // beside it FILE.txt: "index capture_s sequence" per recorded frame. Empty: not recorded.
  std::filesystem::path recording;
  size_t queue = 2;                         // decoded frames waiting for SLAM
  const std::atomic<bool>* stop = nullptr;  // ends the input when set
};

struct LiveSourceStats {
  uint64_t received = 0;   // LiveFrames
  uint64_t delivered = 0;  // to SLAM
  uint64_t dropped = 0;    // pushed out while waiting
  uint64_t rejected = 0;   // undecodable or of another size
  bool ended = false;      // LiveEnd received
  bool disconnected = false;
};

class LiveSource final : public slam::FrameSource {
 public:
  // Reads from `fd` (not owned) on a thread of its own. `dropped` is called for each frame
  // pushed out (on that thread).
  LiveSource(int fd, LiveSourceOptions options, LiveClock& clock,
             std::function<void()> dropped = {});
  ~LiveSource() override;
  LiveSource(const LiveSource&) = delete;
  LiveSource& operator=(const LiveSource&) = delete;

  std::optional<slam::InputFrame> next() override;
  int frameCount() const override { return -1; }
  cv::Size frameSize() const override { return options_.size; }
  std::string description() const override;
  bool live() const override { return true; }

  LiveSourceStats stats() const;
  // What a user should know about the input: refused frames, how it ended. (Drops are the
  // whole pipeline's: MapPublisher::frameDropped.)
  std::vector<std::string> warnings() const;

 private:
  void readLoop();
  bool handle(const proto::ClientMessage& message);  // false once the input has ended
  std::optional<cv::Mat> decode(const proto::LiveFrame& frame);
  void record(const cv::Mat& image, const proto::LiveFrame& frame);
  void reject(const std::string& why);

  int fd_;
  LiveSourceOptions options_;
  LiveClock& clock_;
  std::function<void()> on_dropped_;
  BoundedQueue<slam::InputFrame> frames_;
  std::unique_ptr<media::VideoWriter> video_;
  std::unique_ptr<std::ofstream> index_;  // the recording's FILE.txt
  uint64_t recorded_ = 0;
  mutable std::mutex mutex_;  // stats_, first_rejection_
  LiveSourceStats stats_;
  std::string first_rejection_;
  std::atomic<bool> closing_{false};
  std::thread reader_;
};

}  // namespace semap::stream

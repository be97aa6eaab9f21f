#include "stream/live_source.h"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "core/log.h"
#include "core/media.h"
#include "core/paths.h"
#include "stream/frame_channel.h"

namespace semap::stream {

LiveSource::LiveSource(int fd, LiveSourceOptions options, LiveClock& clock,
                       std::function<void()> dropped)
    : fd_(fd),
      options_(std::move(options)),
      clock_(clock),
      on_dropped_(std::move(dropped)),
      frames_(std::max<size_t>(options_.queue, 1)) {
  if (options_.size.width <= 0 || options_.size.height <= 0)
    throw std::invalid_argument("live source: no frame size");
  if (!options_.recording.empty()) {
    const double fps = options_.fps > 0 ? options_.fps : 15;
    video_ = media::openVideoWriter(options_.recording, cv::CAP_OPENCV_MJPEG,
                                    media::fourcc('M', 'J', 'P', 'G'), fps, options_.size);
    if (!video_)
      throw std::runtime_error("live source: cannot write " + options_.recording.string());
    index_ = std::make_unique<std::ofstream>(options_.recording.string() + ".txt");
    *index_ << "# index capture_s sequence\n";
    index_->precision(17);
  }
  reader_ = std::thread([this] { readLoop(); });
}

LiveSource::~LiveSource() {
  closing_ = true;
  frames_.close();
  if (reader_.joinable()) reader_.join();
}

std::string LiveSource::description() const {
  return "live camera " + std::to_string(options_.size.width) + "x" +
         std::to_string(options_.size.height);
}

std::optional<slam::InputFrame> LiveSource::next() {
  std::optional<slam::InputFrame> frame = frames_.pop();
  if (!frame) return std::nullopt;
  std::lock_guard lock(mutex_);
  frame->index = static_cast<int>(stats_.delivered++);
  return frame;
}

void LiveSource::readLoop() {
  FrameReader reader;
  std::array<char, 1 << 16> buffer{};
  try {
    while (!closing_) {
      if (options_.stop != nullptr && options_.stop->load()) break;
      pollfd p{fd_, POLLIN, 0};
      // Wakes up now and then to see a stop request.
      const int ready = ::poll(&p, 1, 200);
      if (ready < 0 && errno != EINTR) throw std::runtime_error("poll failed");
      if (ready <= 0) continue;
      const ssize_t n = ::read(fd_, buffer.data(), buffer.size());
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        std::lock_guard lock(mutex_);
        stats_.disconnected = true;
        break;
      }
      reader.feed({buffer.data(), static_cast<size_t>(n)});
      bool ended = false;
      while (!ended) {
        const std::optional<std::string> payload = reader.next();
        if (!payload) break;
        proto::ClientMessage message;
        if (!message.ParseFromString(*payload))
          throw std::runtime_error("a message from the server that does not parse");
        ended = !handle(message);
      }
      if (ended) break;
    }
  } catch (const std::exception& e) {
    log::error("live", e.what());
    std::lock_guard lock(mutex_);
    stats_.disconnected = true;
  }
  video_.reset();  // finishes the recording
  if (index_) index_->flush();
  frames_.close();
}

bool LiveSource::handle(const proto::ClientMessage& message) {
  if (message.has_live_end()) {
    std::lock_guard lock(mutex_);
    stats_.ended = true;
    return false;
  }
  if (!message.has_live_frame()) return true;
  const proto::LiveFrame& frame = message.live_frame();
  clock_.arrived(frame.capture_s(), LiveClock::now());
  {
    std::lock_guard lock(mutex_);
    ++stats_.received;
  }
  std::optional<cv::Mat> image = decode(frame);
  if (!image) return true;
  record(*image, frame);
  slam::InputFrame input{0, frame.capture_s(), std::move(*image),
                         indexedFrameName(static_cast<int>(frame.sequence()))};
  if (frames_.pushEvictingOldest(std::move(input)) == 1) {
    {
      std::lock_guard lock(mutex_);
      ++stats_.dropped;
    }
    if (on_dropped_) on_dropped_();
  }
  return true;
}

std::optional<cv::Mat> LiveSource::decode(const proto::LiveFrame& frame) {
  cv::Mat bgr;
  if (frame.has_jpeg()) {
    const std::string& bytes = frame.jpeg();
    bgr = media::decodeImage(
        std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), cv::IMREAD_COLOR);
    if (bgr.empty()) {
      reject("a frame that is not a JPEG or PNG image");
      return std::nullopt;
    }
  } else if (frame.has_rgba()) {
    const size_t expected = static_cast<size_t>(options_.size.area()) * 4;
    if (frame.rgba().size() != expected) {
      reject("a raw frame of " + std::to_string(frame.rgba().size()) + " bytes, not " +
             std::to_string(expected) + " (" + std::to_string(options_.size.width) + "x" +
             std::to_string(options_.size.height) + " RGBA)");
      return std::nullopt;
    }
    const cv::Mat rgba(options_.size, CV_8UC4, const_cast<char*>(frame.rgba().data()));
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  } else {
    reject("a frame without an image");
    return std::nullopt;
  }
  if (bgr.size() != options_.size) {
    reject("a frame of " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
           " in a session of " + std::to_string(options_.size.width) + "x" +
           std::to_string(options_.size.height));
    return std::nullopt;
  }
  return bgr;
}

void LiveSource::record(const cv::Mat& image, const proto::LiveFrame& frame) {
  if (!video_) return;
  video_->write(image);
  *index_ << recorded_++ << ' ' << frame.capture_s() << ' ' << frame.sequence() << '\n';
}

void LiveSource::reject(const std::string& why) {
  std::lock_guard lock(mutex_);
  if (stats_.rejected++ == 0) first_rejection_ = why;
}

LiveSourceStats LiveSource::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

std::vector<std::string> LiveSource::warnings() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  if (stats_.rejected > 0)
    out.push_back(std::to_string(stats_.rejected) + " live frames refused, the first for " +
                  first_rejection_);
  if (stats_.disconnected && !stats_.ended)
    out.push_back("the live client went away without ending the stream; the map covers the " +
                  std::to_string(stats_.received) + " frames received");
  return out;
}

}  // namespace semap::stream

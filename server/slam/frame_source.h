// Where frames come from: a video file (OpenCV with FFmpeg), a folder of images (sorted by
// name), or a TUM RGB-D folder (rgb.txt with timestamps). Each yields BGR images in order
// with their index and timestamp (seconds).
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

namespace semap::slam {

struct InputFrame {
  int index = 0;
  double timestamp = 0;
  cv::Mat image;     // CV_8UC3, BGR
  std::string name;  // the image file's stem; a video frame's indexedFrameName
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual std::optional<InputFrame> next() = 0;  // nullopt at the end
  virtual int frameCount() const = 0;            // -1 when unknown
  virtual cv::Size frameSize() const = 0;
  virtual std::string description() const = 0;  // "video clip.mp4 (H264, 30 fps)" and so on
  virtual bool live() const { return false; }
};

// Opens `input` by what it is: a regular file is a video; a folder with rgb.txt a TUM
// sequence; another folder an image sequence. Throws std::runtime_error naming the input
// and the problem (missing, unreadable, not a video, no images).
std::unique_ptr<FrameSource> openFrameSource(const std::filesystem::path& input);

}  // namespace semap::slam

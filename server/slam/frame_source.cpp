#include "slam/frame_source.h"

#include <algorithm>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "core/media.h"
#include "core/paths.h"

namespace semap::slam {
namespace {

namespace fs = std::filesystem;

// Image sequences without timestamps are assumed to run at video rate.
constexpr double kDefaultFramesPerSecond = 30.0;

[[noreturn]] void fail(const fs::path& input, const std::string& what) {
  throw std::runtime_error(input.string() + ": " + what);
}

cv::Mat toBgr(const cv::Mat& image) {
  if (image.channels() == 3) return image;
  cv::Mat bgr;
  cv::cvtColor(image, bgr, image.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return bgr;
}

class VideoSource final : public FrameSource {
 public:
  explicit VideoSource(const fs::path& path) : path_(path) {
    // FFmpeg, else OpenCV's own MJPEG reader; not GStreamer, which leaks on bad files.
    capture_ = media::openVideo(path.string(), cv::CAP_FFMPEG);
    if (!capture_) capture_ = media::openVideo(path.string(), cv::CAP_OPENCV_MJPEG);
    if (!capture_) fail(path, "not a video OpenCV can open");
    if (!capture_->read(first_) || first_.empty()) fail(path, "no frame could be decoded");
    fps_ = capture_->get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0 && fps_ < 1000)) fps_ = kDefaultFramesPerSecond;
    count_ = static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_COUNT));
    if (count_ <= 0) count_ = -1;
  }

  std::optional<InputFrame> next() override {
    cv::Mat image;
    if (!first_.empty()) {
      image = first_;
      first_.release();
    } else if (!capture_->read(image) || image.empty()) {
      return std::nullopt;
    }
    InputFrame f{index_, index_ / fps_, toBgr(image), indexedFrameName(index_)};
    ++index_;
    return f;
  }
  int frameCount() const override { return count_; }
  cv::Size frameSize() const override {
    return {static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_WIDTH)),
            static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_HEIGHT))};
  }
  std::string description() const override {
    std::ostringstream s;
    s << "video " << path_.filename().string() << " (" << fps_ << " fps)";
    return s.str();
  }

 private:
  fs::path path_;
  std::unique_ptr<media::VideoReader> capture_;
  cv::Mat first_;
  double fps_ = kDefaultFramesPerSecond;
  int count_ = -1, index_ = 0;
};

class ImageListSource final : public FrameSource {
 public:
  ImageListSource(fs::path folder, std::vector<std::pair<double, fs::path>> images,
                  std::string kind)
      : folder_(std::move(folder)), images_(std::move(images)), kind_(std::move(kind)) {
    const cv::Mat first = media::readImage(images_.front().second, cv::IMREAD_COLOR);
    if (first.empty()) fail(images_.front().second, "not an image OpenCV can read");
    size_ = first.size();
  }

  std::optional<InputFrame> next() override {
    if (index_ >= images_.size()) return std::nullopt;
    const auto& [timestamp, path] = images_[index_];
    cv::Mat image = media::readImage(path, cv::IMREAD_COLOR);
    if (image.empty()) fail(path, "not an image OpenCV can read");
    if (image.size() != size_) fail(path, "image size differs from the first image's");
    InputFrame f{static_cast<int>(index_), timestamp, image, path.stem().string()};
    ++index_;
    return f;
  }
  int frameCount() const override { return static_cast<int>(images_.size()); }
  cv::Size frameSize() const override { return size_; }
  std::string description() const override {
    return kind_ + " " + folder_.string() + " (" + std::to_string(images_.size()) + " images)";
  }

 private:
  fs::path folder_;
  std::vector<std::pair<double, fs::path>> images_;
  std::string kind_;
  cv::Size size_;
  size_t index_ = 0;
};

bool isImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  for (const char* e : {".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff"})
    if (ext == e) return true;
  return false;
}

std::unique_ptr<FrameSource> openTum(const fs::path& folder) {
  std::ifstream in(folder / "rgb.txt");
  if (!in) fail(folder / "rgb.txt", "cannot be read");
  std::vector<std::pair<double, fs::path>> images;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double timestamp;
    std::string file;
    if (!(fields >> timestamp >> file))
      fail(folder / "rgb.txt", "line " + std::to_string(line_number) + " is not 'timestamp file'");
    images.emplace_back(timestamp, folder / file);
  }
  if (images.empty()) fail(folder / "rgb.txt", "lists no images");
  return std::make_unique<ImageListSource>(folder, std::move(images), "TUM sequence");
}

std::unique_ptr<FrameSource> openImageFolder(const fs::path& folder) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder))
    if (entry.is_regular_file() && isImageFile(entry.path())) files.push_back(entry.path());
  if (files.empty()) fail(folder, "a folder without images (.png, .jpg, .pgm, ...) or rgb.txt");
  std::sort(files.begin(), files.end());
  std::vector<std::pair<double, fs::path>> images;
  for (size_t i = 0; i < files.size(); ++i)
    images.emplace_back(static_cast<double>(i) / kDefaultFramesPerSecond, files[i]);
  return std::make_unique<ImageListSource>(folder, std::move(images), "image folder");
}

}  // namespace

std::unique_ptr<FrameSource> openFrameSource(const fs::path& input) {
  std::error_code ec;
  if (!fs::exists(input, ec)) fail(input, "no such file or folder");
  if (fs::is_directory(input, ec))
    return fs::exists(input / "rgb.txt") ? openTum(input) : openImageFolder(input);
  return std::make_unique<VideoSource>(input);
}

}  // namespace semap::slam

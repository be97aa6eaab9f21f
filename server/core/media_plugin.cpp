// The media plugin: core/media.h's work done by OpenCV's imgcodecs and videoio, the only
// code of semap that links them (core/CMakeLists.txt builds it as libsemap_media.so).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/media_backend.h"

namespace semap::media {
namespace {

class CaptureReader final : public VideoReader {
 public:
  explicit CaptureReader(cv::VideoCapture capture) : capture_(std::move(capture)) {}
  bool read(cv::Mat& frame) override { return capture_.read(frame); }
  double get(int property) const override { return capture_.get(property); }

 private:
  mutable cv::VideoCapture capture_;  // cv::VideoCapture::get is not const
};

class Writer final : public VideoWriter {
 public:
  explicit Writer(cv::VideoWriter writer) : writer_(std::move(writer)) {}
  ~Writer() override { writer_.release(); }
  void write(const cv::Mat& frame) override { writer_.write(frame); }

 private:
  cv::VideoWriter writer_;
};

class OpenCvBackend final : public MediaBackend {
 public:
  cv::Mat read(const std::string& file, int flags) override { return cv::imread(file, flags); }
  bool write(const std::string& file, const cv::Mat& image,
             const std::vector<int>& params) override {
    return cv::imwrite(file, image, params);
  }
  cv::Mat decode(const cv::Mat& bytes, int flags) override { return cv::imdecode(bytes, flags); }
  bool encode(const std::string& extension, const cv::Mat& image, std::vector<uint8_t>& bytes,
              const std::vector<int>& params) override {
    return cv::imencode(extension, image, bytes, params);
  }
  std::unique_ptr<VideoReader> openVideo(const std::string& source, int api) override {
    cv::VideoCapture capture;
    if (!capture.open(source, api)) return nullptr;
    return std::make_unique<CaptureReader>(std::move(capture));
  }
  std::unique_ptr<VideoReader> openCamera(int index, int api) override {
    cv::VideoCapture capture;
    if (!capture.open(index, api)) return nullptr;
    return std::make_unique<CaptureReader>(std::move(capture));
  }
  std::unique_ptr<VideoWriter> openWriter(const std::string& file, int api, int fourcc, double fps,
                                          cv::Size size) override {
    cv::VideoWriter writer;
    if (!writer.open(file, api, fourcc, fps, size) || !writer.isOpened()) return nullptr;
    return std::make_unique<Writer>(std::move(writer));
  }
};

}  // namespace
}  // namespace semap::media

extern "C" __attribute__((visibility("default"))) semap::media::MediaBackend*
semap_media_backend() {
  static semap::media::OpenCvBackend backend;
  return &backend;
}

// Images and videos, read and written by OpenCV's imgcodecs and videoio, which semap loads on
// first use from its media plugin (libsemap_media.so, beside the executable). Linked into the
// executable, those two bring some 260 shared libraries (GDAL, GStreamer, FFmpeg, DICOM...)
// whose loading cost every semap process 0.18 s on the development machine: most of a short
// command's time, and of a worker's start. A process that never touches an image does not
// load them at all.
//
// Plain PNG files (core/png_decoder.h) are read and decoded here, without the plugin, exactly as
// OpenCV would: image folders are most of what semap reads.
//
// The functions behave as the OpenCV ones named beside them. OpenCV's flags and properties
// (cv::IMREAD_*, cv::IMWRITE_*, cv::CAP_*) are used as they are.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <span>
#include <string>
#include <vector>

namespace semap::media {

// cv::imread: empty where the file cannot be read or decoded.
cv::Mat readImage(const std::filesystem::path& file, int flags = cv::IMREAD_COLOR);
// cv::imwrite: false where it cannot be written.
bool writeImage(const std::filesystem::path& file, const cv::Mat& image,
                const std::vector<int>& params = {});
// cv::imdecode: empty where the bytes are no image.
cv::Mat decodeImage(std::span<const uint8_t> bytes, int flags = cv::IMREAD_COLOR);
// cv::imencode, e.g. extension ".jpg".
bool encodeImage(const std::string& extension, const cv::Mat& image, std::vector<uint8_t>& bytes,
                 const std::vector<int>& params = {});

// A video file, stream or camera being read (cv::VideoCapture).
class VideoReader {
 public:
  virtual ~VideoReader() = default;
  virtual bool read(cv::Mat& frame) = 0;       // false at the end or on an error
  virtual double get(int property) const = 0;  // cv::CAP_PROP_*
};
// A file or URL through the backend `api` (cv::CAP_FFMPEG, ...); null where it cannot open.
std::unique_ptr<VideoReader> openVideo(const std::string& source, int api);
// A camera by index (cv::CAP_V4L2, ...); null where it cannot open.
std::unique_ptr<VideoReader> openCamera(int index, int api);

// A video being written (cv::VideoWriter).
class VideoWriter {
 public:
  virtual ~VideoWriter() = default;
  virtual void write(const cv::Mat& frame) = 0;
};
// Null where the file cannot be opened with that backend and codec.
std::unique_ptr<VideoWriter> openVideoWriter(const std::filesystem::path& file, int api, int fourcc,
                                             double fps, cv::Size size);

// cv::VideoWriter::fourcc.
constexpr int fourcc(char a, char b, char c, char d) {
  return (a & 255) + ((b & 255) << 8) + ((c & 255) << 16) + ((d & 255) << 24);
}

}  // namespace semap::media

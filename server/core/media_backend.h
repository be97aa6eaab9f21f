// What the media plugin (core/media_plugin.cpp, built as libsemap_media.so) gives
// core/media.cpp: one object, from the C function kMediaBackendSymbol, that does the work of
// every function in core/media.h. The plugin is built from the same sources by the same
// compiler, so the interface is C++.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/media.h"

namespace semap::media {

class MediaBackend {
 public:
  virtual ~MediaBackend() = default;
  virtual cv::Mat read(const std::string& file, int flags) = 0;
  virtual bool write(const std::string& file, const cv::Mat& image,
                     const std::vector<int>& params) = 0;
  virtual cv::Mat decode(const cv::Mat& bytes, int flags) = 0;
  virtual bool encode(const std::string& extension, const cv::Mat& image,
                      std::vector<uint8_t>& bytes, const std::vector<int>& params) = 0;
  virtual std::unique_ptr<VideoReader> openVideo(const std::string& source, int api) = 0;
  virtual std::unique_ptr<VideoReader> openCamera(int index, int api) = 0;
  virtual std::unique_ptr<VideoWriter> openWriter(const std::string& file, int api, int fourcc,
                                                  double fps, cv::Size size) = 0;
};

// extern "C" MediaBackend* semap_media_backend(): the plugin's one entry point.
inline constexpr const char* kMediaBackendSymbol = "semap_media_backend";
using MediaBackendEntry = MediaBackend* (*)();

}  // namespace semap::media

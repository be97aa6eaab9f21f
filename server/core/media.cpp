#include "core/media.h"

#include <dlfcn.h>

#include <fstream>
#include <stdexcept>

#include "core/media_backend.h"
#include "core/png_decoder.h"

namespace semap::media {
namespace {

constexpr const char* kPluginName = "libsemap_media.so";

// Beside the executable (semap at the top of the build folder), else where the build put it
// (test executables live in build/tests/).
std::vector<std::filesystem::path> pluginCandidates() {
  std::vector<std::filesystem::path> candidates;
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) candidates.push_back(exe.parent_path() / kPluginName);
  candidates.emplace_back(SEMAP_MEDIA_PLUGIN_PATH);
  return candidates;
}

MediaBackend& loadBackend() {
  std::string tried;
  for (const std::filesystem::path& candidate : pluginCandidates()) {
    void* library = ::dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (library == nullptr) {
      tried += "\n  " + candidate.string() + ": " + ::dlerror();
      continue;
    }
    // Never closed: its objects (readers, writers) may live until the process ends.
    auto entry = reinterpret_cast<MediaBackendEntry>(::dlsym(library, kMediaBackendSymbol));
    if (entry == nullptr) {
      tried += "\n  " + candidate.string() + ": no " + kMediaBackendSymbol;
      continue;
    }
    return *entry();
  }
  throw std::runtime_error(
      std::string("semap's media plugin (") + kPluginName +
      ", which reads and writes images and videos) could not be loaded; tried:" + tried);
}

MediaBackend& backend() {
  static MediaBackend& loaded = loadBackend();
  return loaded;
}

// A PNG file's bytes; nullopt for any other file, or one that cannot be read (OpenCV then
// reads it, or says why not). A PNG is read once: what core does not decode, OpenCV decodes
// from these bytes.
std::optional<std::vector<uint8_t>> readPngFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) return {};
  const std::streamoff size = in.tellg();
  std::vector<uint8_t> bytes(8);
  if (size < static_cast<std::streamoff>(bytes.size())) return {};
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), 8) || !hasPngSignature(bytes)) return {};
  bytes.resize(static_cast<size_t>(size));
  if (!in.read(reinterpret_cast<char*>(bytes.data()) + 8, size - 8)) return {};
  return bytes;
}

}  // namespace

cv::Mat readImage(const std::filesystem::path& file, int flags) {
  if (const auto png = readPngFile(file)) return decodeImage(*png, flags);
  return backend().read(file.string(), flags);
}

bool writeImage(const std::filesystem::path& file, const cv::Mat& image,
                const std::vector<int>& params) {
  return backend().write(file.string(), image, params);
}

cv::Mat decodeImage(std::span<const uint8_t> bytes, int flags) {
  if (bytes.empty()) return {};
  if (std::optional<cv::Mat> image = decodePlainPng(bytes, flags)) return std::move(*image);
  const cv::Mat wrapped(1, static_cast<int>(bytes.size()), CV_8U,
                        const_cast<uint8_t*>(bytes.data()));
  return backend().decode(wrapped, flags);
}

bool encodeImage(const std::string& extension, const cv::Mat& image, std::vector<uint8_t>& bytes,
                 const std::vector<int>& params) {
  return backend().encode(extension, image, bytes, params);
}

std::unique_ptr<VideoReader> openVideo(const std::string& source, int api) {
  return backend().openVideo(source, api);
}

std::unique_ptr<VideoReader> openCamera(int index, int api) {
  return backend().openCamera(index, api);
}

std::unique_ptr<VideoWriter> openVideoWriter(const std::filesystem::path& file, int api, int fourcc,
                                             double fps, cv::Size size) {
  return backend().openWriter(file.string(), api, fourcc, fps, size);
}

}  // namespace semap::media

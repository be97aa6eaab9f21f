// PNG decoding without the media plugin, for the files semap reads most: image folders that
// `semap synth`, ffmpeg and datasets (CamVid, TUM, KITTI) write. Those are 8-bit grey, grey
// with alpha, RGB or RGBA, not interlaced. libdeflate inflates them in one call at about twice
// zlib's speed (1.3 against 2.9 ms for a 640 x 480 RGB frame here), and a process that reads
// only such files never loads OpenCV's imgcodecs and its 240 libraries.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <span>

namespace semap {

// The image exactly as cv::imdecode(bytes, flags) gives it, for flags cv::IMREAD_COLOR,
// cv::IMREAD_GRAYSCALE (grey files) and cv::IMREAD_UNCHANGED; nullopt where the bytes are
// another format, another kind of PNG (16-bit, palette, interlaced, a transparent colour,
// EXIF orientation), other flags, or damaged: the caller then hands them to OpenCV, whose
// answer stands.
std::optional<cv::Mat> decodePlainPng(std::span<const uint8_t> bytes, int flags);

// Whether `bytes` start with the PNG signature.
bool hasPngSignature(std::span<const uint8_t> bytes);

}  // namespace semap

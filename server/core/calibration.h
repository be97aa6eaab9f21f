// Which camera a sequence was taken with: a calib.json file, a named preset (the TUM RGB-D
// cameras with their published intrinsics and distortion), calib.json found beside the input,
// or, with nothing given, a 60-degree horizontal field of view, which the caller must report.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/camera.h"

namespace semap {

struct Calibration {
  PinholeCamera camera;
  std::string source;    // "preset tum-fr1", "file calib.json", "assumed 60-degree field of view"
  bool assumed = false;  // no calibration was given or found
};

// The spec that asks for self-calibration even where a calib.json lies beside the input.
inline constexpr const char* kSelfCalibrationSpec = "self";

// Horizontal field of view assumed without a calibration: a typical phone or webcam lens.
inline constexpr double kAssumedFieldOfViewDeg = 60.0;

std::vector<std::string> calibrationPresets();

// `spec` is empty (look beside the input, else assume), a preset name, a JSON file path, or
// kSelfCalibrationSpec (assume, as if nothing were given: the caller self-calibrates).
// Checks that the camera matches the input's `width` x `height`; throws
// std::invalid_argument with the reason otherwise.
Calibration resolveCalibration(const std::string& spec, const std::filesystem::path& input,
                               int width, int height);

}  // namespace semap

#include "core/calibration.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace semap {
namespace {

namespace fs = std::filesystem;

struct Preset {
  const char* name;
  PinholeCamera camera;
};

PinholeCamera tum(double fx, double fy, double cx, double cy, std::array<double, 5> distortion) {
  PinholeCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.distortion = distortion;
  return c;
}

// The TUM RGB-D benchmark's published colour camera intrinsics (Freiburg 1, 2 and 3;
// Freiburg 3's images are already undistorted).
const std::vector<Preset>& presets() {
  static const std::vector<Preset> all = {
      {"tum-fr1", tum(517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633})},
      {"tum-fr2", tum(520.9, 521.0, 325.1, 249.7, {0.2312, -0.7849, -0.0033, -0.0001, 0.9172})},
      {"tum-fr3", tum(535.4, 539.2, 320.1, 247.6, {0, 0, 0, 0, 0})},
  };
  return all;
}

PinholeCamera readFile(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("calibration " + path.string() + ": cannot be read");
  try {
    return PinholeCamera::fromJson(nlohmann::json::parse(in));
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument("calibration " + path.string() + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("calibration " + path.string() + ": " + e.what());
  }
}

std::string assumedSource() {
  return "assumed " + std::to_string(static_cast<int>(kAssumedFieldOfViewDeg)) +
         "-degree horizontal field of view";
}

}  // namespace

std::vector<std::string> calibrationPresets() {
  std::vector<std::string> names;
  for (const Preset& p : presets()) names.emplace_back(p.name);
  return names;
}

Calibration resolveCalibration(const std::string& spec, const fs::path& input, int width,
                               int height) {
  Calibration c;
  if (spec == kSelfCalibrationSpec) {
    c.camera = PinholeCamera::fromFieldOfView(width, height, kAssumedFieldOfViewDeg);
    c.source = assumedSource();
    c.assumed = true;
  } else if (!spec.empty()) {
    bool found = false;
    for (const Preset& p : presets())
      if (spec == p.name) {
        c.camera = p.camera;
        c.source = "preset " + spec;
        found = true;
      }
    if (!found) {
      if (!fs::exists(spec))
        throw std::invalid_argument("calibration '" + spec +
                                    "': neither a preset (tum-fr1, tum-fr2, tum-fr3) nor a file");
      c.camera = readFile(spec);
      c.source = "file " + spec;
    }
  } else {
    const fs::path folder = fs::is_directory(input) ? input : input.parent_path();
    if (fs::exists(folder / "calib.json")) {
      c.camera = readFile(folder / "calib.json");
      c.source = "file " + (folder / "calib.json").string();
    } else {
      c.camera = PinholeCamera::fromFieldOfView(width, height, kAssumedFieldOfViewDeg);
      c.source = assumedSource();
      c.assumed = true;
    }
  }
  try {
    c.camera.validate();
    c.camera.checkImageSize(width, height);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("calibration (" + c.source + "): " + e.what());
  }
  return c;
}

}  // namespace semap

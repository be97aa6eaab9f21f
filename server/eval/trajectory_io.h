// TUM trajectory files: one pose per line, "timestamp tx ty tz qx qy qz qw", '#' comments.
// The pose maps the camera frame to the world frame (world_from_camera).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/transform.h"

namespace semap::eval {

struct TimedPose {
  double t_s = 0;
  SE3 world_from_camera;
};

// Throws std::runtime_error with the file and line number for anything unreadable: fewer
// than 8 numbers, NaN, a zero quaternion, timestamps that go backwards.
std::vector<TimedPose> readTumTrajectory(const std::filesystem::path& file);
// Parses the text of a TUM file; `source` names it in errors.
std::vector<TimedPose> parseTumTrajectory(const std::string& text, const std::string& source);
void writeTumTrajectory(const std::filesystem::path& file, const std::vector<TimedPose>& poses);

}  // namespace semap::eval

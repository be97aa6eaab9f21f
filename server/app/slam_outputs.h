// The files a SLAM run leaves behind (shared by `semap slam` and `semap map`):
// trajectory.txt, keyframes.txt (TUM format, world_from_camera), points.ply (binary, x y z
// red green blue keyframe), report.json (with keyframe_list: each keyframe's id, input frame,
// timestamp, Sim3 scale and pose revision). All written atomically. Returns the report.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "eval/trajectory_io.h"
#include "slam/slam_runner.h"

namespace semap::app {

// Every frame with a pose, as trajectory.txt holds them.
std::vector<eval::TimedPose> estimatedTrajectory(const slam::SlamSystem& system);

// What a command says on stderr about the camera it mapped with: the self-calibration's estimate,
// or a warning where the camera was assumed. `command` prefixes the line ("semap map").
void reportCalibration(const std::string& command, const slam::SlamRun& run);

nlohmann::json writeSlamOutputs(const slam::SlamRun& run, const slam::SlamOptions& options,
                                const std::filesystem::path& directory);

}  // namespace semap::app

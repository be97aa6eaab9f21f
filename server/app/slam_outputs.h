// The files a SLAM run leaves behind (shared by `semap slam` and `semap map`):
// trajectory.txt, keyframes.txt (TUM format, world_from_camera), points.ply (binary, x y z
// red green blue keyframe), report.json (with keyframe_list: each keyframe's id, input frame,
// timestamp, Sim3 scale and pose revision). All written atomically. Returns the report.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "eval/trajectory_io.h"
#include "slam/slam_runner.h"

namespace semap::app {

// Every frame with a pose, as trajectory.txt holds them.
std::vector<eval::TimedPose> estimatedTrajectory(const slam::SlamSystem& system);

nlohmann::json writeSlamOutputs(const slam::SlamRun& run, const slam::SlamOptions& options,
                                const std::filesystem::path& directory);

}  // namespace semap::app

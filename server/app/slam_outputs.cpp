#include "app/slam_outputs.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <iterator>
#include <map>

#include "core/atomic_file.h"
#include "eval/trajectory_io.h"
#include "map/ply.h"

namespace semap::app {
namespace {

eval::TimedPose timed(double t, const Sim3& world_from_camera) {
  // A TUM pose is the camera's position and orientation; the Sim3 scale only sizes the
  // camera frame's units, which a trajectory does not show.
  return {t, world_from_camera.rigid()};
}

// Every keyframe's semi-dense points in the world frame, with colour and keyframe id; returns
// how many.
size_t writeKeyframeCloud(const std::filesystem::path& file, const slam::SlamSystem& system) {
  // The cloud as it is written: 20 bytes a point, where a table of doubles takes 56.
  struct Point {
    Eigen::Vector3f world;
    uint8_t r, g, b;
    int keyframe;
  };
  std::vector<Point> points;
  for (const auto& [keyframe, pose] : system.keyframes())
    for (const slam::KeyframePoint& p : slam::keyframePoints(*keyframe)) {
      const Eigen::Vector3d w = pose.world_from_keyframe * p.position.cast<double>();
      points.push_back({w.cast<float>(), p.r, p.g, p.b, keyframe->id});
    }
  auto rows = [&](size_t first, size_t count, double* out) {
    for (size_t i = first; i < first + count; ++i) {
      const Point& p = points[i];
      const double row[] = {p.world.x(),
                            p.world.y(),
                            p.world.z(),
                            static_cast<double>(p.r),
                            static_cast<double>(p.g),
                            static_cast<double>(p.b),
                            static_cast<double>(p.keyframe)};
      out = std::copy(std::begin(row), std::end(row), out);
    }
  };
  const map::PlyAppendedColumns columns{{{"x", "float"},
                                         {"y", "float"},
                                         {"z", "float"},
                                         {"red", "uchar"},
                                         {"green", "uchar"},
                                         {"blue", "uchar"},
                                         {"keyframe", "int"}},
                                        rows};
  map::writePly(file, points.size(), columns,
                {"semap slam: semi-dense keyframe points, world frame"});
  return points.size();
}

}  // namespace

std::vector<eval::TimedPose> estimatedTrajectory(const slam::SlamSystem& system) {
  std::vector<eval::TimedPose> trajectory;
  for (const auto& [t, pose] : system.trajectory()) trajectory.push_back(timed(t, pose));
  return trajectory;
}

void reportCalibration(const std::string& command, const slam::SlamRun& run) {
  if (run.calibration.assumed)
    std::cerr << command << ": WARNING: no calibration given or found; " << run.calibration.source
              << ". Give --calib for a consistent map.\n";
  else if (run.self_calibration)
    std::cerr << command << ": camera " << run.calibration.source << " ("
              << run.self_calibration->views << " views of the first "
              << run.self_calibration->frames << " frames, "
              << static_cast<int>(std::lround(run.self_calibration->seconds * 1000)) << " ms)\n";
}

nlohmann::json writeSlamOutputs(const slam::SlamRun& run, const slam::SlamOptions& options,
                                const std::filesystem::path& directory) {
  const slam::SlamSystem& system = *run.system;
  const std::vector<eval::TimedPose> trajectory = estimatedTrajectory(system);
  eval::writeTumTrajectory(directory / "trajectory.txt", trajectory);

  std::vector<eval::TimedPose> keyframe_poses;
  nlohmann::json keyframe_list = nlohmann::json::array();
  for (const auto& [keyframe, pose] : system.keyframes()) {
    keyframe_poses.push_back(timed(keyframe->frame->timestamp, pose.world_from_keyframe));
    keyframe_list.push_back({{"id", keyframe->id},
                             {"frame", keyframe->frame->index},
                             {"timestamp", keyframe->frame->timestamp},
                             {"scale", pose.world_from_keyframe.scale()},
                             {"revision", pose.revision}});
  }
  eval::writeTumTrajectory(directory / "keyframes.txt", keyframe_poses);
  const size_t points = writeKeyframeCloud(directory / "points.ply", system);

  const slam::SlamStats stats = system.stats();
  nlohmann::json states = nlohmann::json::array();
  std::map<std::string, int> counts;
  for (const slam::FrameRecord& r : system.frames()) {
    if (r.index < 0) continue;
    states.push_back(slam::stateName(r.state));
    ++counts[slam::stateName(r.state)];
  }
  nlohmann::json warnings = nlohmann::json::array();
  for (const std::string& w : run.warnings) warnings.push_back(w);
  if (run.calibration.assumed)
    warnings.push_back("no calibration given or found: " + run.calibration.source);
  if (stats.frames_lost > 0)
    warnings.push_back(std::to_string(stats.frames_lost) + " frames lost (no pose written)");
  if (stats.resets > 0)
    warnings.push_back("the map collapsed after initialisation and was restarted " +
                       std::to_string(stats.resets) + " time(s)");
  if (trajectory.empty()) warnings.push_back("no frame was tracked");
  auto stage = [](const slam::StageTiming& t) {
    return nlohmann::json{{"count", t.count},
                          {"mean_ms", t.meanMs()},
                          {"fps", t.meanMs() > 0 ? 1000.0 / t.meanMs() : 0.0}};
  };
  nlohmann::json calibration = {{"source", run.calibration.source},
                                {"assumed", run.calibration.assumed},
                                {"input_camera", run.calibration.camera.toJson()},
                                {"rectified_camera", run.camera.toJson()}};
  if (run.self_calibration) calibration["self_calibration"] = run.self_calibration->toJson();
  const nlohmann::json report = {
      {"input", run.source},
      {"calibration", calibration},
      {"options", options.toJson()},
      {"frames", run.frames_read},
      {"tracked", static_cast<int>(trajectory.size())},
      {"keyframes", static_cast<int>(keyframe_poses.size())},
      {"keyframe_list", keyframe_list},
      {"points", points},
      {"state_counts", counts},
      {"states", states},
      {"relocalisations", stats.relocalisations},
      {"resets", stats.resets},
      {"loop_closures", stats.optimiser.loop_closures},
      {"loop_attempts", stats.optimiser.loop_attempts},
      {"graph_edges", stats.optimiser.edges},
      {"bundle_adjustments", stats.optimiser.bundle_adjustments},
      {"timings",
       {{"wall_s", run.seconds},
        {"read_s", run.read_seconds},
        {"frames_per_second", run.seconds > 0 ? run.frames_read / run.seconds : 0.0},
        {"tracking", stage(stats.tracking)},
        {"initialisation", stage(stats.initialisation)},
        {"mapping", stage(stats.mapping)},
        {"graph", stage(stats.graph)}}},
      {"warnings", warnings},
  };
  writeFileAtomically(directory / "report.json", report.dump(2) + "\n");
  return report;
}

}  // namespace semap::app

// Real sequences from Debian's visp-images-data (installed by scripts/install-deps.sh):
// `cube`, 80 real frames over a textured poster and a cube with no intrinsics (the default
// field of view must do), and `Castle-simu`, 40 frames of an almost textureless castle
// model with a ground-truth pose per frame.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "eval/trajectory_error.h"
#include "slam/slam_runner.h"
#include "support/temp_dir.h"

namespace semap::slam {
namespace {

namespace fs = std::filesystem;

fs::path vispImages() {
  const char* env = std::getenv("SEMAP_VISP_IMAGES");
  return env ? fs::path(env) : fs::path("/usr/share/visp-images-data/ViSP-images");
}

bool requireVisp() {
  if (fs::exists(vispImages() / "cube")) return true;
  ADD_FAILURE() << vispImages() << " is missing: install the Debian package visp-images-data "
                << "(scripts/install-deps.sh does) or set SEMAP_VISP_IMAGES";
  return false;
}

int tracked(const SlamRun& run) {
  int n = 0;
  for (const FrameRecord& r : run.system->frames()) n += r.hasPose() ? 1 : 0;
  return n;
}

TEST(RealData, CubeTracksEveryFrameWithTheDefaultFieldOfView) {
  if (!requireVisp()) return;
  SlamRunOptions options;
  options.input = vispImages() / "cube";
  options.self_calibration.enabled = false;  // the guess itself, as this test's name says
  const SlamRun run = runSlam(options);
  EXPECT_TRUE(run.calibration.assumed);
  EXPECT_EQ(run.frames_read, 80);
  EXPECT_EQ(tracked(run), 80);
}

// ViSP's CameraPose files hold camera_from_object as a 4x4 matrix.
std::vector<eval::TimedPose> castleGroundTruth(const fs::path& folder, int frames) {
  std::vector<eval::TimedPose> poses;
  for (int i = 1; i <= frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "Camera_%03d.txt", i);
    std::ifstream in(folder / name);
    Eigen::Matrix4d m;
    for (int k = 0; k < 16; ++k) in >> m(k / 4, k % 4);
    if (!in) throw std::runtime_error("cannot read " + (folder / name).string());
    poses.push_back({(i - 1) / 30.0, SE3::fromMatrix(m).inverse()});
  }
  return poses;
}

TEST(RealData, CastleSimuTracksMostFramesAndReportsItsError) {
  if (!requireVisp()) return;
  const fs::path castle = vispImages() / "mbt-depth/Castle-simu";
  const test::TempDir dir("semap-castle");
  // Config/chateau.xml: px = py = 700, u0 = 320, v0 = 240.
  std::ofstream(dir.path() / "calib.json")
      << R"({"width": 640, "height": 480, "fx": 700, "fy": 700, "cx": 320, "cy": 240})";
  SlamRunOptions options;
  options.input = castle / "Images";
  options.calibration = (dir.path() / "calib.json").string();
  const SlamRun run = runSlam(options);
  EXPECT_EQ(run.frames_read, 40);
  EXPECT_GE(tracked(run), 36);
  std::vector<eval::TimedPose> estimate;
  for (const auto& [t, pose] : run.system->trajectory()) estimate.push_back({t, pose.rigid()});
  const eval::TrajectoryError error =
      eval::evaluateTrajectory(estimate, castleGroundTruth(castle / "CameraPose", 40));
  std::cout << "Castle-simu: " << tracked(run) << "/40 frames, ATE " << error.ate_rmse_m
            << " m = " << 100 * error.ate_rmse_m / error.ground_truth_length_m << " % of "
            << error.ground_truth_length_m << " m\n";
  EXPECT_LT(error.ate_rmse_m, 0.25 * error.ground_truth_length_m);  // sanity, not a target
}

}  // namespace
}  // namespace semap::slam

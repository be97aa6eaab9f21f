// Self-calibration where the camera is known: from exact tracks with noise (the estimator
// alone), and from clips rendered through a plain and a distorting lens (the focal length
// within 2 % and k1 within 0.03 of the renderer's); a clip
// that only turns, and one too short, keep the guess and say why.
#include "slam/self_calibration.h"

#include <gtest/gtest.h>

#include <iostream>
#include <random>

#include "rendered_clip.h"

namespace semap::slam {
namespace {

SelfCalibration calibrated(synth::Scene scene, const std::string& trajectory, int frames,
                           const PinholeCamera& truth, const SelfCalibrationOptions& options = {}) {
  RenderedClip clip(std::move(scene), trajectory, frames, truth);
  const PinholeCamera guess = PinholeCamera::fromFieldOfView(truth.width, truth.height, 60);
  const SelfCalibration c = selfCalibrate(clip, guess, options);
  std::cout << trajectory << " at " << truth.horizontalFieldOfView() << " degrees, k1 "
            << truth.distortion[0] << ": " << (c.estimated ? c.summary() : c.reason) << "; "
            << c.views << " views, " << c.points << " points, rms " << c.rms_px << " px, "
            << c.seconds << " s\n";
  return c;
}

void expectRecovered(const SelfCalibration& c, const PinholeCamera& truth) {
  ASSERT_TRUE(c.estimated) << c.reason;
  EXPECT_NEAR(c.camera.fx, truth.fx, 0.02 * truth.fx);
  EXPECT_EQ(c.camera.fx, c.camera.fy);
  EXPECT_NEAR(c.camera.distortion[0], truth.distortion[0], 0.03);
  EXPECT_GT(c.focal_std, 0);
  EXPECT_LT(c.rms_px, 0.5);
}

// Tracks as a perfect tracker with 0.3 px of noise would give them: the room's walls seen
// along the handheld path, each track at most 12 views long.
ViewTracks exactTracks(const PinholeCamera& truth) {
  const synth::Scene scene = synth::indoorRoom(1);
  const std::vector<SE3> poses = synth::makeTrajectory(scene, "handheld", 240, 1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::normal_distribution<double> noise(0, 0.3);
  const Eigen::Vector3d middle(0.3, 0.2, 1.3), half(2.5, 2.5, 1.3);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 3000; ++i) {
    Eigen::Vector3d p(unit(rng), unit(rng), unit(rng));
    p[i % 3] = unit(rng) > 0 ? 1 : -1;  // on a wall, the floor or the ceiling
    points.push_back(middle + p.cwiseProduct(half));
  }
  ViewTracks tracks;
  tracks.size = {truth.width, truth.height};
  tracks.frames_read = static_cast<int>(poses.size());
  std::vector<std::vector<std::pair<int, Eigen::Vector2d>>> whole(points.size());
  for (size_t f = 0; f < poses.size(); f += 6) {
    const int view = static_cast<int>(tracks.view_frames.size());
    tracks.view_frames.push_back(static_cast<int>(f));
    for (size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector3d q = poses[f].inverse() * points[k];
      if (q.z() < 0.2) continue;
      const Eigen::Vector2d px = truth.distortedPixel(q.head<2>() / q.z());
      if (px.x() < 0 || px.y() < 0 || px.x() > truth.width - 1 || px.y() > truth.height - 1)
        continue;
      whole[k].push_back({view, px + Eigen::Vector2d(noise(rng), noise(rng))});
    }
  }
  for (const auto& track : whole)
    for (size_t i = 0; i + 1 < track.size(); i += 12)
      tracks.tracks.emplace_back(
          track.begin() + static_cast<std::ptrdiff_t>(i),
          track.begin() + static_cast<std::ptrdiff_t>(std::min(track.size(), i + 12)));
  return tracks;
}

TEST(SelfCalibration, RecoversTheLensFromExactTracks) {
  PinholeCamera truth = PinholeCamera::fromFieldOfView(320, 240, 70);
  truth.distortion[0] = -0.15;
  const SelfCalibration c =
      selfCalibrateFromTracks(exactTracks(truth), PinholeCamera::fromFieldOfView(320, 240, 60), {});
  std::cout << (c.estimated ? c.summary() : c.reason) << "; truth fx " << truth.fx << "\n";
  ASSERT_TRUE(c.estimated) << c.reason;
  EXPECT_NEAR(c.camera.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(c.camera.distortion[0], truth.distortion[0], 0.02);
  EXPECT_GT(c.focal_std, 0);  // says how sure it is
  EXPECT_NEAR(c.rms_px, 0.3, 0.05);
}

TEST(SelfCalibration, FindsAPlainWideLensInARenderedRoom) {
  const PinholeCamera truth = PinholeCamera::fromFieldOfView(320, 240, 90);
  expectRecovered(calibrated(synth::indoorRoom(1), "handheld", 300, truth), truth);
}

TEST(SelfCalibration, FindsADistortingLensInARenderedRoom) {
  // The strongest barrel distortion OpenCV's model draws at 75 degrees without folding back
  // inside the image is k1 -0.16.
  PinholeCamera truth = PinholeCamera::fromFieldOfView(320, 240, 75);
  truth.distortion = {-0.14, 0, 0, 0, 0};
  expectRecovered(calibrated(synth::indoorRoom(1), "handheld", 300, truth), truth);
}

TEST(SelfCalibration, AClipThatOnlyTurnsKeepsTheGuessSayingWhy) {
  // rotation_start holds the camera still for its first fifth while it pans.
  const PinholeCamera truth = PinholeCamera::fromFieldOfView(320, 240, 75);
  SelfCalibrationOptions options;
  options.tracks.max_frames = 55;
  const SelfCalibration c = calibrated(synth::indoorRoom(1), "rotation_start", 300, truth, options);
  EXPECT_FALSE(c.estimated);
  EXPECT_NE(c.reason.find("turned"), std::string::npos) << c.reason;
  EXPECT_DOUBLE_EQ(c.camera.fx, PinholeCamera::fromFieldOfView(320, 240, 60).fx);
}

TEST(SelfCalibration, AShortClipKeepsTheGuessSayingWhy) {
  const PinholeCamera truth = PinholeCamera::fromFieldOfView(320, 240, 75);
  const SelfCalibration c = calibrated(synth::indoorRoom(1), "handheld", 8, truth);
  EXPECT_FALSE(c.estimated);
  EXPECT_NE(c.reason.find("too short"), std::string::npos) << c.reason;
  EXPECT_EQ(c.frames, 8);
}

}  // namespace
}  // namespace semap::slam

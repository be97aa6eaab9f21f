// The ground truth is consistent: warping a frame into another with its depth and the two
// poses reproduces the other frame's colour and labels where nothing occludes; depth and
// labels agree; rendering is deterministic; ray/box intersection is exact.
#include "synth/renderer.h"

#include <gtest/gtest.h>

#include <iostream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "synth/scene.h"
#include "synth/trajectory.h"

namespace semap::synth {
namespace {

struct WarpStats {
  size_t compared = 0;
  double mean_abs_error = 0;  // grey levels, mean over pixels and channels
  double label_agreement = 0;
};

cv::Vec3f bilinear(const cv::Mat& rgb, double u, double v) {
  const int x = static_cast<int>(std::floor(u)), y = static_cast<int>(std::floor(v));
  const double a = u - x, b = v - y;
  cv::Vec3f out(0, 0, 0);
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const double w = (dx ? a : 1 - a) * (dy ? b : 1 - b);
      const cv::Vec3b p = rgb.at<cv::Vec3b>(y + dy, x + dx);
      out += cv::Vec3f(p[0], p[1], p[2]) * static_cast<float>(w);
    }
  return out;
}

bool depthSmooth(const cv::Mat& depth, int x, int y, float z, float tolerance) {
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const float d = depth.at<float>(y + dy, x + dx);
      if (!(d > 0) || std::abs(d - z) > tolerance * z) return false;
    }
  return true;
}

// Warps `a` into `b` and compares, skipping pixels near depth edges (colour there mixes two
// surfaces through supersampling) and occluded ones (depth in `b` disagrees).
WarpStats warp(const RenderedFrame& a, const SE3& world_from_a, const RenderedFrame& b,
               const SE3& world_from_b, const PinholeCamera& camera) {
  const SE3 b_from_a = world_from_b.inverse() * world_from_a;
  WarpStats s;
  double error = 0;
  size_t same_label = 0;
  for (int y = 1; y < camera.height - 1; ++y)
    for (int x = 1; x < camera.width - 1; ++x) {
      const float z = a.depth.at<float>(y, x);
      if (!(z > 0) || !depthSmooth(a.depth, x, y, z, 0.02f)) continue;
      const Eigen::Vector3d p_b = b_from_a * camera.unproject(x, y, z);
      if (p_b.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.project(p_b);
      if (uv.x() < 1 || uv.y() < 1 || uv.x() > camera.width - 3 || uv.y() > camera.height - 3)
        continue;
      const int bx = static_cast<int>(uv.x()), by = static_cast<int>(uv.y());
      if (!depthSmooth(b.depth, bx + 1, by + 1, static_cast<float>(p_b.z()), 0.02f) ||
          !depthSmooth(b.depth, bx, by, static_cast<float>(p_b.z()), 0.02f))
        continue;
      const cv::Vec3b ca = a.rgb.at<cv::Vec3b>(y, x);
      const cv::Vec3f cb = bilinear(b.rgb, uv.x(), uv.y());
      for (int c = 0; c < 3; ++c) error += std::abs(ca[c] - cb[c]) / 3.0;
      same_label +=
          a.label.at<uint8_t>(y, x) == b.label.at<uint8_t>(static_cast<int>(std::lround(uv.y())),
                                                           static_cast<int>(std::lround(uv.x())));
      ++s.compared;
    }
  if (s.compared > 0) {
    s.mean_abs_error = error / s.compared;
    s.label_agreement = static_cast<double>(same_label) / s.compared;
  }
  return s;
}

class GroundTruthConsistency
    : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

TEST_P(GroundTruthConsistency, WarpedFramesMatch) {
  const auto& [scene_name, trajectory] = GetParam();
  const Scene scene = sceneByName(scene_name, 3);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  const std::vector<SE3> poses = makeTrajectory(scene, trajectory, 40, 3);
  const RenderedFrame first = render(scene, camera, poses[20]);
  for (int k : {1, 4, 10}) {
    const RenderedFrame other = render(scene, camera, poses[20 + k]);
    const WarpStats s = warp(first, poses[20], other, poses[20 + k], camera);
    SCOPED_TRACE(scene_name + "/" + trajectory + " k = " + std::to_string(k));
    std::cout << scene_name << "/" << trajectory << " k = " << k << ": " << s.compared
              << " pixels, mean abs error " << s.mean_abs_error << ", labels agree "
              << s.label_agreement << "\n";
    // At least a quarter of the image (the outdoor sky, a third of it, has no depth).
    EXPECT_GT(s.compared, static_cast<size_t>(camera.width * camera.height / 4));
    EXPECT_LT(s.mean_abs_error, 3.0);  // grey levels of 255
    EXPECT_GT(s.label_agreement, 0.995);
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, GroundTruthConsistency,
                         ::testing::Values(std::make_tuple("indoor", "handheld"),
                                           std::make_tuple("outdoor", "driving")));

TEST(Renderer, WarpCheckCatchesAWrongPose) {
  // The same check with a pose that is 1 degree off must fail clearly: the test can fail.
  const Scene scene = indoorRoom(3);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  const std::vector<SE3> poses = makeTrajectory(scene, "handheld", 30, 3);
  const RenderedFrame a = render(scene, camera, poses[10]);
  const RenderedFrame b = render(scene, camera, poses[15]);
  const SE3 wrong =
      poses[15] * SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.0175, Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d::Zero());
  const double right_error = warp(a, poses[10], b, poses[15], camera).mean_abs_error;
  const double wrong_error = warp(a, poses[10], b, wrong, camera).mean_abs_error;
  std::cout << "true pose: " << right_error << ", 1 degree off: " << wrong_error << "\n";
  EXPECT_GT(wrong_error, 3.0);  // above the consistency test's bound
  EXPECT_GT(wrong_error, 3 * right_error);
}

// A lens with distortion shows each point where OpenCV's model (cv::projectPoints) puts it:
// every point the pinhole camera sees lands, in the distorted render, at a pixel with its
// depth and label. With the distortion ignored (the pixel the pinhole puts it at), most do
// not: the check can fail.
TEST(Renderer, ADistortedLensShowsEachPointWhereOpenCvsModelPutsIt) {
  const Scene scene = indoorRoom(3);
  const PinholeCamera pinhole = PinholeCamera::fromFieldOfView(320, 240, 70);
  PinholeCamera lens = pinhole;
  lens.distortion = {-0.28, 0.07, 0.0008, -0.0012, 0.0};
  const SE3 pose = makeTrajectory(scene, "handheld", 30, 3)[12];
  const RenderedFrame straight = render(scene, pinhole, pose);
  const RenderedFrame bent = render(scene, lens, pose);

  std::vector<cv::Point3d> points;
  std::vector<uint8_t> labels;
  for (int y = 2; y < pinhole.height - 2; y += 3)
    for (int x = 2; x < pinhole.width - 2; x += 3) {
      const float z = straight.depth.at<float>(y, x);
      if (!(z > 0) || !depthSmooth(straight.depth, x, y, z, 0.01f)) continue;
      const Eigen::Vector3d p = pinhole.unproject(x, y, z);
      points.emplace_back(p.x(), p.y(), p.z());
      labels.push_back(straight.label.at<uint8_t>(y, x));
    }
  ASSERT_GT(points.size(), 3000u);
  const cv::Matx33d k(lens.fx, 0, lens.cx, 0, lens.fy, lens.cy, 0, 0, 1);
  std::vector<cv::Point2d> pixels;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k,
                    std::vector<double>(lens.distortion.begin(), lens.distortion.end()), pixels);
  auto agreement = [&](bool through_the_lens) {
    size_t inside = 0, agree = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector2d straight_uv = pinhole.project({points[i].x, points[i].y, points[i].z});
      const cv::Point2d uv =
          through_the_lens ? pixels[i] : cv::Point2d(straight_uv.x(), straight_uv.y());
      const int u = static_cast<int>(std::lround(uv.x)), v = static_cast<int>(std::lround(uv.y));
      if (u < 1 || v < 1 || u >= lens.width - 1 || v >= lens.height - 1) continue;
      ++inside;
      const float z = bent.depth.at<float>(v, u);
      agree += std::abs(z - points[i].z) < 0.02 * points[i].z &&
               bent.label.at<uint8_t>(v, u) == labels[i];
    }
    std::cout << (through_the_lens ? "through the lens: " : "lens ignored: ") << agree << " of "
              << inside << " points agree\n";
    return inside > 0 ? static_cast<double>(agree) / inside : 0.0;
  };
  EXPECT_GT(agreement(true), 0.98);
  EXPECT_LT(agreement(false), 0.8);
}

TEST(Renderer, DepthLabelsAndNormalsAgree) {
  const Scene scene = outdoorStreet(5);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  const RenderedFrame f = render(scene, camera, makeTrajectory(scene, "driving", 1, 5)[0]);
  size_t sky = 0;
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      const bool is_sky = f.label.at<uint8_t>(y, x) == *scene.sky_label;
      const float d = f.depth.at<float>(y, x);
      ASSERT_EQ(is_sky, d == 0.f) << "at " << x << "," << y;
      const cv::Vec3f n = f.normal.at<cv::Vec3f>(y, x);
      if (!is_sky) {
        ASSERT_NEAR(cv::norm(n), 1.0, 1e-4);
      }
      sky += is_sky;
    }
  EXPECT_GT(sky, 0u);
}

// Traffic adds movers after the static street, which stays as it was; the motion mask is
// exactly where the movers are seen; everything else renders the same at any time.
TEST(Renderer, TrafficMovesOnlyTheMoversAndTheMaskFollowsThem) {
  const Scene still = outdoorStreet(5), busy = outdoorStreet(5, true);
  EXPECT_FALSE(still.hasTraffic());
  ASSERT_TRUE(busy.hasTraffic());
  ASSERT_GT(busy.boxes.size(), still.boxes.size());
  for (size_t i = 0; i < busy.boxes.size(); ++i) {
    EXPECT_EQ(busy.boxes[i].moving(), i >= still.boxes.size()) << "box " << i;
    if (i < still.boxes.size()) {
      EXPECT_EQ(busy.boxes[i].center, still.boxes[i].center);
    }
  }
  EXPECT_THROW(sceneByName("indoor", 1, true), std::invalid_argument);

  const PinholeCamera camera = PinholeCamera::fromFieldOfView(160, 120, 62.7);
  const SE3 pose = makeTrajectory(busy, "driving", 1, 5)[0];
  const RenderedFrame a = render(busy.at(0.0), camera, pose, {.supersampling = 1});
  const RenderedFrame b = render(busy.at(1.5), camera, pose, {.supersampling = 1});
  const RenderedFrame s = render(still, camera, pose, {.supersampling = 1});
  size_t moving = 0, changed = 0;
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      const bool in_a = a.moving.at<uint8_t>(y, x) != 0, in_b = b.moving.at<uint8_t>(y, x) != 0;
      moving += in_a;
      if (in_a) {
        const std::string name = busy.classes.classes[a.label.at<uint8_t>(y, x)].name;
        EXPECT_TRUE(name == "car" || name == "pedestrian" || name == "bicyclist") << name;
      }
      if (!in_a && !in_b) {  // the static street, the same at both instants and without traffic
        ASSERT_EQ(a.depth.at<float>(y, x), b.depth.at<float>(y, x)) << x << "," << y;
        ASSERT_EQ(a.depth.at<float>(y, x), s.depth.at<float>(y, x)) << x << "," << y;
      }
      changed += in_a && a.depth.at<float>(y, x) != b.depth.at<float>(y, x);
    }
  EXPECT_GT(moving, 50u);
  EXPECT_GT(changed, moving / 4);
}

// A moving box carries its texture: the hit on the displaced box from a displaced eye is the
// hit on the box at rest, surface coordinates included.
TEST(Renderer, AMovingBoxCarriesItsTexture) {
  Box box;
  box.center = Eigen::Vector3f(1, 2, 0.5f);
  box.half_size = Eigen::Vector3f(0.9f, 2.1f, 0.5f);
  const Eigen::Vector3f eye(0.3f, -6, 1.2f),
      direction = Eigen::Vector3f(0.05f, 1, -0.1f).normalized();
  const auto rest = intersect(box, eye, direction, 0.01f, 100);
  box.velocity = Eigen::Vector3f(0, 4, 0);
  box.displacement = box.velocity * 1.25f;
  const auto moved = intersect(box, eye + box.displacement, direction, 0.01f, 100);
  ASSERT_TRUE(rest && moved);
  EXPECT_TRUE(moved->moving);
  EXPECT_FALSE(rest->moving);
  EXPECT_NEAR(moved->t, rest->t, 1e-4);
  EXPECT_NEAR(moved->u, rest->u, 1e-4);
  EXPECT_NEAR(moved->v, rest->v, 1e-4);
}

TEST(Renderer, DeterministicAndEveryClassVisibleSomewhere) {
  for (const char* name : {"indoor", "outdoor"}) {
    const Scene scene = sceneByName(name, 11);
    const PinholeCamera camera = PinholeCamera::fromFieldOfView(160, 120, 62.7);
    const auto poses = makeTrajectory(scene, scene.sky_label ? "driving" : "handheld", 300, 11);
    const RenderedFrame a = render(scene, camera, poses[0]);
    const RenderedFrame b = render(scene, camera, poses[0], {.threads = 1});
    EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0) << name;
    EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0) << name;
    std::vector<bool> seen(scene.classes.size(), false);
    for (size_t i = 0; i < poses.size(); i += 10) {
      const cv::Mat labels = render(scene, camera, poses[i], {.supersampling = 1}).label;
      for (int y = 0; y < labels.rows; ++y)
        for (int x = 0; x < labels.cols; ++x)
          if (labels.at<uint8_t>(y, x) < seen.size()) seen[labels.at<uint8_t>(y, x)] = true;
    }
    for (size_t c = 0; c < seen.size(); ++c)
      EXPECT_TRUE(seen[c]) << name << ": class " << scene.classes.classes[c].name << " never seen";
  }
}

TEST(Intersect, OutwardAndInwardBoxes) {
  Box box;
  box.center = {0, 0, 5};
  box.half_size = {1, 1, 1};
  for (int f = 0; f < 6; ++f) box.face_material[f] = static_cast<uint16_t>(f);
  const auto hit = intersect(box, {0, 0, 0}, {0, 0, 1}, 0.01f, 100.f);
  ASSERT_TRUE(hit);
  EXPECT_FLOAT_EQ(hit->t, 4.f);
  EXPECT_EQ(hit->material, 4);  // the -z face
  EXPECT_FLOAT_EQ(hit->normal.z(), -1.f);
  EXPECT_FALSE(intersect(box, {0, 0, 0}, {0, 0, -1}, 0.01f, 100.f));
  EXPECT_FALSE(intersect(box, {0, 0, 0}, {0, 0, 1}, 0.01f, 3.f));    // beyond t_max
  EXPECT_FALSE(intersect(box, {3, 0, 0}, {0, 0, 1}, 0.01f, 100.f));  // parallel, outside

  box.inward = true;
  const auto inside = intersect(box, {0, 0, 5}, {1, 0, 0}, 0.01f, 100.f);
  ASSERT_TRUE(inside);
  EXPECT_FLOAT_EQ(inside->t, 1.f);
  EXPECT_EQ(inside->material, 1);             // the +x face
  EXPECT_FLOAT_EQ(inside->normal.x(), -1.f);  // facing back into the room
}

}  // namespace
}  // namespace semap::synth

// reconstructViews (slam/lens_bundle.h): the incremental reconstruction the lens bundle starts
// from.
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>

#include "slam/lens_bundle.h"
#include "slam/two_view_geometry.h"
#include "slam/two_view_initialiser.h"

namespace semap::slam {
namespace {

// A starting pair needs this rotation-compensated parallax (radians; 0.03 is 17 px at 640
// pixels over 60 degrees) and this many common tracks; a later view needs this many
// triangulated tracks to be placed by PnP.
constexpr double kGoodParallax = 0.03, kMinParallax = 0.005;
constexpr int kMinCommon = 60, kMinPnpPoints = 30;
constexpr int kPairReach = 4;  // a pair's views at most this many views apart
constexpr double kMaxReprojectionPx = 3.0, kMinAngleDeg = 0.5;

using Normalised = std::vector<std::vector<std::optional<Eigen::Vector2d>>>;  // [track][view]

// Every observation's normalised ray under `camera` (nullopt where the track missed the view).
Normalised normalise(const ViewTracks& tracks, const PinholeCamera& camera) {
  const size_t views = tracks.view_frames.size();
  Normalised out(tracks.tracks.size(), std::vector<std::optional<Eigen::Vector2d>>(views));
  for (size_t t = 0; t < tracks.tracks.size(); ++t)
    for (const auto& [view, pixel] : tracks.tracks[t])
      out[t][view] = camera.undistortedRay(pixel.x(), pixel.y());
  return out;
}

std::vector<size_t> commonTracks(const Normalised& rays, int a, int b) {
  std::vector<size_t> common;
  for (size_t t = 0; t < rays.size(); ++t)
    if (rays[t][a] && rays[t][b]) common.push_back(t);
  return common;
}

Eigen::Vector3d homogeneous(const Eigen::Vector2d& n) { return Eigen::Vector3d(n.x(), n.y(), 1); }

// The pair of nearby views to start from: the first with good parallax, else the one with the
// most; nullopt when no pair has even kMinParallax (the camera only turned or stood still).
std::optional<std::pair<int, int>> startingPair(const Normalised& rays, int views) {
  std::optional<std::pair<int, int>> best;
  double best_parallax = kMinParallax;
  for (int a = 0; a + 1 < views; ++a)
    for (int b = a + 1; b < views && b <= a + kPairReach; ++b) {
      const std::vector<size_t> common = commonTracks(rays, a, b);
      if (static_cast<int>(common.size()) < kMinCommon) continue;
      std::vector<Eigen::Vector3d> from, to;
      for (size_t t : common) {
        from.push_back(homogeneous(*rays[t][a]).normalized());
        to.push_back(homogeneous(*rays[t][b]).normalized());
      }
      const double parallax = rotationCompensatedParallax(from, to);
      if (parallax >= kGoodParallax) return std::pair(a, b);
      if (parallax > best_parallax) {
        best_parallax = parallax;
        best = std::pair(a, b);
      }
    }
  return best;
}

// linearTriangulation, checked for depth, reprojection and angle.
std::optional<Eigen::Vector3d> triangulate(const Eigen::Vector2d& n1, const SE3& pose1,
                                           const Eigen::Vector2d& n2, const SE3& pose2,
                                           double focal) {
  const std::optional<Eigen::Vector3d> found = linearTriangulation(n1, pose1, n2, pose2);
  if (!found) return std::nullopt;
  const Eigen::Vector3d& point = *found;
  for (const auto& [pose, seen] : {std::pair(&pose1, &n1), std::pair(&pose2, &n2)}) {
    const Eigen::Vector3d q = *pose * point;
    if (q.z() <= 0) return std::nullopt;
    if ((q.head<2>() / q.z() - *seen).norm() * focal > kMaxReprojectionPx) return std::nullopt;
  }
  const Eigen::Vector3d ray1 = point - pose1.inverse().translation();
  const Eigen::Vector3d ray2 = point - pose2.inverse().translation();
  const double angle = std::atan2(ray1.cross(ray2).norm(), ray1.dot(ray2));
  if (angle < kMinAngleDeg * M_PI / 180) return std::nullopt;
  return point;
}

// Triangulates every track not yet placed that two placed views saw (the first and the last
// of them: the widest baseline among them, as views follow the camera).
void triangulateNew(const Normalised& rays, double focal, ViewReconstruction* r) {
  for (size_t t = 0; t < rays.size(); ++t) {
    if (r->points[t]) continue;
    int first = -1, last = -1;
    for (size_t v = 0; v < rays[t].size(); ++v)
      if (rays[t][v] && r->camera_from_world[v]) {
        if (first < 0) first = static_cast<int>(v);
        last = static_cast<int>(v);
      }
    if (first < 0 || first == last) continue;
    r->points[t] = triangulate(*rays[t][first], *r->camera_from_world[first], *rays[t][last],
                               *r->camera_from_world[last], focal);
  }
}

// Places `view` by PnP on the placed tracks it saw; false when too few agree.
bool placeView(const Normalised& rays, int view, double focal, ViewReconstruction* r) {
  std::vector<cv::Point3d> world;
  std::vector<cv::Point2d> seen;
  for (size_t t = 0; t < rays.size(); ++t)
    if (r->points[t] && rays[t][view]) {
      const Eigen::Vector3d& p = *r->points[t];
      world.emplace_back(p.x(), p.y(), p.z());
      seen.emplace_back(rays[t][view]->x(), rays[t][view]->y());
    }
  if (static_cast<int>(world.size()) < kMinPnpPoints) return false;
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const cv::Mat identity = cv::Mat::eye(3, 3, CV_64F);
  if (!cv::solvePnPRansac(world, seen, identity, cv::noArray(), rvec, tvec, false, 200,
                          static_cast<float>(2.0 / focal), 0.999, inliers) ||
      static_cast<int>(inliers.size()) < kMinPnpPoints)
    return false;
  std::vector<cv::Point3d> world_in;
  std::vector<cv::Point2d> seen_in;
  for (int i : inliers) {
    world_in.push_back(world[i]);
    seen_in.push_back(seen[i]);
  }
  cv::solvePnP(world_in, seen_in, identity, cv::noArray(), rvec, tvec, true);
  cv::Mat rotation;
  cv::Rodrigues(rvec, rotation);
  r->camera_from_world[view] = poseFromCv(rotation, tvec);
  return true;
}

}  // namespace

int ViewReconstruction::registered() const {
  return static_cast<int>(std::count_if(camera_from_world.begin(), camera_from_world.end(),
                                        [](const auto& p) { return p.has_value(); }));
}

ViewReconstruction reconstructViews(const ViewTracks& tracks, const PinholeCamera& camera) {
  const int views = static_cast<int>(tracks.view_frames.size());
  ViewReconstruction r;
  r.camera_from_world.resize(views);
  r.points.resize(tracks.tracks.size());
  const Normalised rays = normalise(tracks, camera);
  const std::optional<std::pair<int, int>> pair = startingPair(rays, views);
  if (!pair) {
    r.failure = "no two views with parallax: the camera only turned or stood still";
    return r;
  }
  const auto [a, b] = *pair;
  std::vector<cv::Point2d> from, to;
  for (size_t t : commonTracks(rays, a, b)) {
    from.emplace_back(rays[t][a]->x(), rays[t][a]->y());
    to.emplace_back(rays[t][b]->x(), rays[t][b]->y());
  }
  cv::Mat mask;
  const cv::Mat essential = cv::findEssentialMat(from, to, 1.0, cv::Point2d(0, 0), cv::RANSAC,
                                                 0.999, 1.0 / camera.fx, mask);
  cv::Mat rotation, translation;
  if (essential.rows != 3 || essential.cols != 3 ||
      cv::recoverPose(essential, from, to, rotation, translation, 1.0, cv::Point2d(0, 0), mask) <
          kMinCommon) {
    r.failure = "the starting views' geometry did not verify";
    return r;
  }
  r.first = a;
  r.second = b;
  r.camera_from_world[a] = SE3();
  SE3 second = poseFromCv(rotation, translation);
  r.camera_from_world[b] = SE3(second.rotation(), second.translation().normalized());
  triangulateNew(rays, camera.fx, &r);
  // The rest, the view that sees the most placed tracks first.
  std::vector<bool> tried(views, false);
  for (;;) {
    int next = -1, most = 0;
    for (int v = 0; v < views; ++v) {
      if (r.camera_from_world[v] || tried[v]) continue;
      int seen = 0;
      for (size_t t = 0; t < rays.size(); ++t) seen += r.points[t] && rays[t][v] ? 1 : 0;
      if (seen > most) {
        most = seen;
        next = v;
      }
    }
    if (next < 0) break;
    tried[next] = true;
    if (placeView(rays, next, camera.fx, &r)) triangulateNew(rays, camera.fx, &r);
  }
  return r;
}

}  // namespace semap::slam

#include "slam/window_bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

namespace semap::slam {
namespace {

// Pixels compared per point: the point and its four diagonal neighbours (DSO uses eight;
// five keep a point's residual block small and still span its gradient).
constexpr int kPattern = 5;
constexpr std::array<int, kPattern> kPatternX = {0, 1, -1, 1, -1};
constexpr std::array<int, kPattern> kPatternY = {0, 1, 1, -1, -1};
// A point must lie this far inside its host and land this far inside a target (pixels at
// the level): its pattern reaches one pixel out and the bicubic interpolator two more.
constexpr double kMargin = 3;
// Fewer adjusted points of the newest keyframe than this say nothing reliable of its scale.
constexpr size_t kMinScalePoints = 20;

using Grid = ceres::Grid2D<float, 1>;
using Interpolator = ceres::BiCubicInterpolator<Grid>;

// One keyframe in the problem: its image at the level and its rigid pose in world units
// (world_from_keyframe without the scale; the points carry the scale instead).
struct View {
  const PyramidLevel* level = nullptr;
  std::unique_ptr<Grid> grid;
  std::unique_ptr<Interpolator> image;
  Eigen::Quaterniond rotation;
  Eigen::Vector3d translation;
  double scale = 1;  // world lengths per map length of the keyframe
};

// A host point's pattern compared with a target keyframe: target intensity minus host.
struct Observation {
  const Interpolator* target;
  const PinholeCamera* camera;  // at the level; one camera for every keyframe
  double x, y;                  // host pixel at the level
  std::array<double, kPattern> host_intensity;

  template <typename T>
  void residuals(const Eigen::Quaternion<T>& host_q, const Eigen::Matrix<T, 3, 1>& host_t,
                 const Eigen::Quaternion<T>& target_q, const Eigen::Matrix<T, 3, 1>& target_t,
                 const T& idepth, T* residual) const {
    const PinholeCamera& c = *camera;
    for (size_t i = 0; i < kPattern; ++i) {
      const Eigen::Matrix<T, 3, 1> ray(T((x + kPatternX[i] - c.cx) / c.fx),
                                       T((y + kPatternY[i] - c.cy) / c.fy), T(1.0));
      const Eigen::Matrix<T, 3, 1> world = host_q * (ray / idepth) + host_t;
      const Eigen::Matrix<T, 3, 1> p = target_q.conjugate() * (world - target_t);
      T intensity;
      target->Evaluate(c.fy * p.y() / p.z() + c.cy, c.fx * p.x() / p.z() + c.cx, &intensity);
      residual[i] = intensity - host_intensity[i];
    }
  }
};

// Both keyframes held: only the point's inverse depth is free.
struct HeldPosesResidual {
  Observation observation;
  Eigen::Quaterniond host_q, target_q;
  Eigen::Vector3d host_t, target_t;

  template <typename T>
  bool operator()(const T* idepth, T* residual) const {
    observation.residuals<T>(host_q.cast<T>(), host_t.cast<T>(), target_q.cast<T>(),
                             target_t.cast<T>(), idepth[0], residual);
    return true;
  }
};

// The newest keyframe is the host or the target; the other is held.
struct NewestPoseResidual {
  Observation observation;
  bool newest_is_host;
  Eigen::Quaterniond held_q;
  Eigen::Vector3d held_t;

  template <typename T>
  bool operator()(const T* q, const T* t, const T* idepth, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> free_q(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> free_t(t);
    const Eigen::Quaternion<T> other_q = held_q.cast<T>();
    const Eigen::Matrix<T, 3, 1> other_t = held_t.cast<T>();
    if (newest_is_host)
      observation.residuals<T>(free_q, free_t, other_q, other_t, idepth[0], residual);
    else
      observation.residuals<T>(other_q, other_t, free_q, free_t, idepth[0], residual);
    return true;
  }
};

struct WindowPoint {
  size_t host;
  double x, y;
  double idepth;       // world units: the parameter
  double idepth_host;  // the host's map units, as its depth map had it
  int observations = 0;
};

// The points of one keyframe worth adjusting: per cell the one with the smallest relative
// variance, if small enough, and of those the most certain.
std::vector<WindowPoint> selectPoints(const Keyframe& keyframe, size_t host, double scale,
                                      int level, int cell_size,
                                      const WindowBundleOptions& options) {
  const auto& points = keyframe.reference->levels[static_cast<size_t>(level)];
  const PinholeCamera& camera = keyframe.frame->pyramid.level(level).camera;
  const int cells_x = (camera.width + cell_size - 1) / cell_size;
  const int cells_y = (camera.height + cell_size - 1) / cell_size;
  auto relative = [&](size_t i) {
    return points[i].variance / (points[i].idepth * points[i].idepth);
  };
  std::vector<long> best(static_cast<size_t>(cells_x * cells_y), -1);
  for (size_t i = 0; i < points.size(); ++i) {
    const ReferencePoint& p = points[i];
    if (!(p.idepth > 0) || relative(i) > options.max_variance) continue;
    if (p.x < kMargin || p.y < kMargin || p.x > camera.width - 1 - kMargin ||
        p.y > camera.height - 1 - kMargin)
      continue;
    long& cell = best[static_cast<size_t>(static_cast<int>(p.y) / cell_size * cells_x +
                                          static_cast<int>(p.x) / cell_size)];
    if (cell < 0 || relative(i) < relative(static_cast<size_t>(cell))) cell = static_cast<long>(i);
  }
  std::vector<size_t> chosen;
  for (long i : best)
    if (i >= 0) chosen.push_back(static_cast<size_t>(i));
  const size_t limit = static_cast<size_t>(options.points_per_keyframe);
  if (chosen.size() > limit) {
    std::nth_element(chosen.begin(), chosen.begin() + static_cast<long>(limit), chosen.end(),
                     [&](size_t a, size_t b) { return relative(a) < relative(b); });
    chosen.resize(limit);
    std::sort(chosen.begin(), chosen.end());  // the same order each run, whatever nth_element did
  }
  std::vector<WindowPoint> out;
  for (size_t i : chosen)
    out.push_back({host, points[i].x, points[i].y, points[i].idepth / scale, points[i].idepth});
  return out;
}

View makeView(const BundleKeyframe& k, int level) {
  View view;
  view.level = &k.keyframe->frame->pyramid.level(level);
  const cv::Mat& image = view.level->image;
  view.grid = std::make_unique<Grid>(image.ptr<float>(), 0, image.rows, 0, image.cols);
  view.image = std::make_unique<Interpolator>(*view.grid);
  view.rotation = k.world_from_keyframe.rotation();
  view.translation = k.world_from_keyframe.translation();
  view.scale = k.world_from_keyframe.scale();
  return view;
}

// The adjustment on one pyramid level, from `newest`'s pose and scale.
WindowBundleResult adjustOnLevel(const BundleKeyframe& newest,
                                 const std::vector<BundleKeyframe>& fixed, int level,
                                 const WindowBundleOptions& options) {
  WindowBundleResult result;
  // About as many cells on every level: the cell shrinks with the image.
  const int cell_size = std::max(1, options.cell >> (level - options.level));
  // View 0 is the newest keyframe, the one adjusted.
  std::vector<View> views;
  views.push_back(makeView(newest, level));
  for (const BundleKeyframe& k : fixed) views.push_back(makeView(k, level));
  std::vector<WindowPoint> points;
  for (size_t k = 0; k < views.size(); ++k) {
    const Keyframe& keyframe = k == 0 ? *newest.keyframe : *fixed[k - 1].keyframe;
    const auto selected = selectPoints(keyframe, k, views[k].scale, level, cell_size, options);
    points.insert(points.end(), selected.begin(), selected.end());
  }

  ceres::Problem problem;
  View& adjusted = views[0];
  problem.AddParameterBlock(adjusted.rotation.coeffs().data(), 4,
                            new ceres::EigenQuaternionManifold());
  problem.AddParameterBlock(adjusted.translation.data(), 3);
  const double loss_scale = options.huber * std::sqrt(kPattern);  // Huber on the pattern's norm
  for (WindowPoint& point : points) {
    const View& host = views[point.host];
    const PinholeCamera& camera = host.level->camera;
    Observation observation{nullptr, &camera, point.x, point.y, {}};
    for (size_t i = 0; i < kPattern; ++i)
      observation.host_intensity[i] =
          sampleBilinear(host.level->image, static_cast<float>(point.x + kPatternX[i]),
                         static_cast<float>(point.y + kPatternY[i]));
    // The targets the point lands in, and whether the newest keyframe is one of them.
    const Eigen::Vector3d world =
        host.rotation * (camera.unproject(point.x, point.y, 1.0) / point.idepth) + host.translation;
    std::vector<size_t> targets;
    for (size_t t = 0; t < views.size(); ++t) {
      if (t == point.host) continue;
      const View& target = views[t];
      const Eigen::Vector3d p = target.rotation.conjugate() * (world - target.translation);
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.project(p);
      if (uv.x() < kMargin || uv.y() < kMargin || uv.x() > camera.width - 1 - kMargin ||
          uv.y() > camera.height - 1 - kMargin)
        continue;
      const double centre = sampleBilinear(target.level->image, static_cast<float>(uv.x()),
                                           static_cast<float>(uv.y()));
      if (std::abs(centre - observation.host_intensity[0]) > options.max_initial_residual) continue;
      targets.push_back(t);
    }
    // A held keyframe's point that the newest does not see is decoupled from the adjusted
    // pose: its inverse depth alone would move, and nothing of it reaches the result.
    if (point.host != 0 && (targets.empty() || targets.front() != 0)) continue;
    for (size_t t : targets) {
      const View& target = views[t];
      observation.target = target.image.get();
      auto* loss = new ceres::HuberLoss(loss_scale);
      if (point.host != 0 && t != 0) {
        auto* cost =
            new ceres::AutoDiffCostFunction<HeldPosesResidual, kPattern, 1>(new HeldPosesResidual{
                observation, host.rotation, target.rotation, host.translation, target.translation});
        problem.AddResidualBlock(cost, loss, &point.idepth);
      } else {
        const View& held = point.host == 0 ? target : host;
        auto* cost = new ceres::AutoDiffCostFunction<NewestPoseResidual, kPattern, 4, 3, 1>(
            new NewestPoseResidual{observation, point.host == 0, held.rotation, held.translation});
        problem.AddResidualBlock(cost, loss, adjusted.rotation.coeffs().data(),
                                 adjusted.translation.data(), &point.idepth);
      }
      ++point.observations;
      ++result.residual_blocks;
    }
    // Keeps every point in front of its host while the solver searches.
    if (point.observations > 0) problem.SetParameterLowerBound(&point.idepth, 0, 1e-6);
  }
  if (result.residual_blocks == 0) return result;

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;  // the inverse depths eliminated first
  solver.max_num_iterations = options.iterations;
  solver.num_threads = 1;  // the graph thread's work: the tracker and mapper have the others
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  if (!summary.IsSolutionUsable()) return result;

  // The newest keyframe's scale: how its own map's inverse depths relate to the adjusted
  // ones (world = scale x map lengths), over its points that something else saw.
  std::vector<double> ratios;
  for (const WindowPoint& point : points)
    if (point.host == 0 && point.observations > 0)
      ratios.push_back(point.idepth_host / point.idepth);
  if (ratios.size() < kMinScalePoints) return result;
  std::nth_element(ratios.begin(), ratios.begin() + static_cast<long>(ratios.size() / 2),
                   ratios.end());
  result.world_from_keyframe =
      Sim3(adjusted.rotation, adjusted.translation, ratios[ratios.size() / 2]);
  result.valid = true;
  return result;
}

}  // namespace

WindowBundleResult adjustNewestKeyframe(const BundleKeyframe& newest,
                                        const std::vector<BundleKeyframe>& fixed,
                                        const WindowBundleOptions& options) {
  WindowBundleResult result;
  if (fixed.size() < 2) return result;
  // Coarse to fine: a coarse level's wide basin first, then the precision of the finer ones.
  BundleKeyframe current = newest;
  for (int level = options.coarsest_level; level >= options.level; --level) {
    const WindowBundleResult r = adjustOnLevel(current, fixed, level, options);
    if (!r.valid) return result;
    if (level == options.coarsest_level) result.initial_cost = r.initial_cost;
    result.final_cost = r.final_cost;
    result.residual_blocks = r.residual_blocks;
    current.world_from_keyframe = r.world_from_keyframe;
  }
  result.world_from_keyframe = current.world_from_keyframe;
  result.valid = true;
  return result;
}

}  // namespace semap::slam

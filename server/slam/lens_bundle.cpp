// adjustLens (slam/lens_bundle.h): the bundle adjustment with the focal length and radial
// distortion free.
#include "slam/lens_bundle.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/SparseCholesky>
#include <array>
#include <cmath>
#include <limits>

namespace semap::slam {
namespace {

constexpr double kMinDepth = 1e-6;
constexpr double kBehind = 1e6;  // the reprojection error of a point behind the camera, px

// A world point seen in a view: OpenCV's radial model on the normalised point, then the focal
// length and the (fixed) principal point; observations are the input's distorted pixels.
struct LensReprojection {
  LensReprojection(const Eigen::Vector2d& seen, double centre_x, double centre_y)
      : uv(seen), cx(centre_x), cy(centre_y) {}

  template <typename T>
  bool operator()(const T* rotation, const T* translation, const T* point, const T* focal,
                  const T* k1, const T* k2, T* residual) const {
    T q[3];
    ceres::AngleAxisRotatePoint(rotation, point, q);
    for (int i = 0; i < 3; ++i) q[i] += translation[i];
    // A step that puts a point behind a camera is refused (Ceres tries a shorter one).
    if (q[2] <= T(kMinDepth)) return false;
    const T x = q[0] / q[2], y = q[1] / q[2];
    const T r2 = x * x + y * y;
    const T radial = T(1) + k1[0] * r2 + k2[0] * r2 * r2;
    residual[0] = focal[0] * x * radial + T(cx) - T(uv.x());
    residual[1] = focal[0] * y * radial + T(cy) - T(uv.y());
    return true;
  }

  Eigen::Vector2d uv;
  double cx, cy;
};

constexpr int kMinViewObservations = 20;

struct Observation {
  size_t track;
  int view;
  Eigen::Vector2d pixel;
};

struct BundleState {
  std::vector<std::array<double, 3>> rotation, translation;  // per view
  std::vector<std::array<double, 3>> point;                  // per track
  double focal = 0, k1 = 0, k2 = 0;
};

double focalFor(const PinholeCamera& camera, double fov_deg) {
  return PinholeCamera::fromFieldOfView(camera.width, camera.height, fov_deg).fx;
}

double depthIn(const BundleState& s, const Observation& o) {
  double q[3];
  ceres::AngleAxisRotatePoint(s.rotation[o.view].data(), s.point[o.track].data(), q);
  return q[2] + s.translation[o.view][2];
}

Eigen::Vector2d project(const BundleState& s, const Observation& o, const PinholeCamera& camera) {
  const LensReprojection cost(o.pixel, camera.cx, camera.cy);
  double residual[2];
  if (!cost(s.rotation[o.view].data(), s.translation[o.view].data(), s.point[o.track].data(),
            &s.focal, &s.k1, &s.k2, residual))
    return {kBehind, kBehind};  // behind the camera: no observation explains that
  return {residual[0], residual[1]};
}

// The variances of the one-dimensional blocks `of`, from the inverse of the Gauss-Newton
// Hessian J^T J at the solution (NaN where it cannot be had). A faint Tikhonov term keeps
// directions the data leave nearly free (points far off) from making it singular; Ceres's own
// covariance refuses such a Jacobian outright.
std::vector<double> marginalVariances(ceres::Problem& problem, const std::vector<double*>& of) {
  std::vector<double> variances(of.size(), std::numeric_limits<double>::quiet_NaN());
  std::vector<double*> blocks;
  problem.GetParameterBlocks(&blocks);
  std::erase_if(blocks, [&](double* b) { return problem.IsParameterBlockConstant(b); });
  std::vector<int> column(of.size(), -1);
  int columns = 0;
  for (double* b : blocks) {
    for (size_t i = 0; i < of.size(); ++i)
      if (b == of[i]) column[i] = columns;
    columns += problem.ParameterBlockTangentSize(b);
  }
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = blocks;
  evaluate.num_threads = 1;
  ceres::CRSMatrix jacobian;
  if (!problem.Evaluate(evaluate, nullptr, nullptr, nullptr, &jacobian)) return variances;
  std::vector<Eigen::Triplet<double>> entries;
  for (int row = 0; row < jacobian.num_rows; ++row)
    for (int k = jacobian.rows[row]; k < jacobian.rows[row + 1]; ++k)
      entries.emplace_back(row, jacobian.cols[k], jacobian.values[k]);
  Eigen::SparseMatrix<double> j(jacobian.num_rows, columns);
  j.setFromTriplets(entries.begin(), entries.end());
  Eigen::SparseMatrix<double> hessian = j.transpose() * j;
  double trace = 0;
  for (int c = 0; c < columns; ++c) trace += hessian.coeff(c, c);
  const double damping = 1e-12 * trace / std::max(1, columns);
  for (int c = 0; c < columns; ++c) hessian.coeffRef(c, c) += damping;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(hessian);
  if (solver.info() != Eigen::Success) return variances;
  for (size_t i = 0; i < of.size(); ++i) {
    if (column[i] < 0) continue;
    Eigen::VectorXd unit = Eigen::VectorXd::Zero(columns);
    unit[column[i]] = 1;
    variances[i] = solver.solve(unit)[column[i]];
  }
  return variances;
}

// One solve over `observations` into `result`'s cost, and with `with_covariance` the lens's
// standard deviations, scaled by `result->rms_px`.
void solve(BundleState& s, const std::vector<Observation>& observations,
           const ViewReconstruction& r, const PinholeCamera& camera,
           const LensBundleOptions& options, bool with_covariance, LensBundleResult* result) {
  ceres::Problem problem;
  for (const Observation& o : observations)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LensReprojection, 2, 3, 3, 3, 1, 1, 1>(
                                 new LensReprojection(o.pixel, camera.cx, camera.cy)),
                             new ceres::HuberLoss(options.huber_px), s.rotation[o.view].data(),
                             s.translation[o.view].data(), s.point[o.track].data(), &s.focal, &s.k1,
                             &s.k2);
  // The gauge: the first view is the world, the second one unit away.
  if (observations.empty()) return;
  for (double* block : {s.rotation[r.first].data(), s.translation[r.first].data()})
    if (problem.HasParameterBlock(block)) problem.SetParameterBlockConstant(block);
  if (problem.HasParameterBlock(s.translation[r.second].data()))
    problem.SetManifold(s.translation[r.second].data(), new ceres::SphereManifold<3>());
  problem.SetParameterLowerBound(&s.focal, 0, focalFor(camera, options.max_fov_deg));
  problem.SetParameterUpperBound(&s.focal, 0, focalFor(camera, options.min_fov_deg));
  if (options.radial_coefficients < 1) problem.SetParameterBlockConstant(&s.k1);
  if (options.radial_coefficients < 2) problem.SetParameterBlockConstant(&s.k2);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = options.iterations;
  // The focal length and the distortion lie along a long flat valley: stop late.
  solver.function_tolerance = 1e-10;
  solver.parameter_tolerance = 1e-10;
  solver.gradient_tolerance = 1e-14;
  solver.num_threads = 1;  // deterministic
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  result->robust_cost = summary.final_cost / std::max<size_t>(1, observations.size());
  if (!with_covariance) return;
  std::vector<double*> lens = {&s.focal, &s.k1, &s.k2};
  lens.resize(static_cast<size_t>(1 + std::clamp(options.radial_coefficients, 0, 2)));
  const std::vector<double> variance = marginalVariances(problem, lens);
  double* out[] = {&result->focal_std, &result->k1_std, &result->k2_std};
  // The Jacobian assumes unit residuals; the measured reprojection noise scales them.
  for (size_t i = 0; i < lens.size(); ++i) *out[i] = std::sqrt(variance[i]) * result->rms_px;
}

double rmsOf(const BundleState& s, const std::vector<Observation>& observations,
             const PinholeCamera& camera) {
  double sum2 = 0;
  for (const Observation& o : observations) sum2 += project(s, o, camera).squaredNorm();
  return observations.empty() ? 0
                              : std::sqrt(sum2 / (2.0 * static_cast<double>(observations.size())));
}

// Drops the observations the solve could not explain (bad tracks), then the points left with
// one observation and the views with few, which would leave the bundle free to move them.
void dropUnexplained(const ViewTracks& tracks, const ViewReconstruction& r,
                     const PinholeCamera& camera, const LensBundleOptions& options,
                     const BundleState& s, std::vector<Observation>& observations) {
  const size_t views = r.camera_from_world.size();
  std::erase_if(observations, [&](const Observation& o) {
    return project(s, o, camera).norm() > options.outlier_px;
  });
  for (size_t before = 0; before != observations.size();) {
    before = observations.size();
    std::vector<int> per_track(tracks.tracks.size(), 0), per_view(views, 0);
    for (const Observation& o : observations) {
      ++per_track[o.track];
      ++per_view[o.view];
    }
    std::erase_if(observations, [&](const Observation& o) {
      return per_track[o.track] < 2 ||
             (per_view[o.view] < kMinViewObservations && o.view != r.first && o.view != r.second);
    });
  }
}

}  // namespace

LensBundleResult adjustLens(const ViewTracks& tracks, ViewReconstruction& r,
                            const PinholeCamera& camera, const LensBundleOptions& options) {
  BundleState s;
  const size_t views = r.camera_from_world.size();
  s.rotation.resize(views);
  s.translation.resize(views);
  for (size_t v = 0; v < views; ++v) {
    if (!r.camera_from_world[v]) continue;
    const Eigen::AngleAxisd aa(r.camera_from_world[v]->rotation());
    const Eigen::Vector3d w = aa.angle() * aa.axis(), t = r.camera_from_world[v]->translation();
    s.rotation[v] = {w.x(), w.y(), w.z()};
    s.translation[v] = {t.x(), t.y(), t.z()};
  }
  s.point.resize(tracks.tracks.size());
  std::vector<Observation> observations;
  for (size_t t = 0; t < tracks.tracks.size(); ++t) {
    if (!r.points[t]) continue;
    s.point[t] = {r.points[t]->x(), r.points[t]->y(), r.points[t]->z()};
    for (const auto& [view, pixel] : tracks.tracks[t])
      if (r.camera_from_world[view]) observations.push_back({t, view, pixel});
  }
  s.focal = camera.fx;
  s.k1 = camera.distortion[0];
  s.k2 = camera.distortion[1];
  // The reconstruction's points are in front of the views that placed them, not always of
  // every view that saw them: those observations start out of the problem.
  std::erase_if(observations, [&](const Observation& o) { return depthIn(s, o) <= kMinDepth; });
  LensBundleResult result;
  solve(s, observations, r, camera, options, false, &result);
  dropUnexplained(tracks, r, camera, options, s, observations);
  result.rms_px = rmsOf(s, observations, camera);  // the noise the covariance is scaled by
  if (options.final_pass) {
    solve(s, observations, r, camera, options, true, &result);
    result.rms_px = rmsOf(s, observations, camera);
  }
  result.camera = camera;
  result.camera.fx = result.camera.fy = s.focal;
  result.camera.distortion = {s.k1, s.k2, 0, 0, 0};
  result.observations = static_cast<int>(observations.size());
  std::vector<bool> used(tracks.tracks.size(), false);
  for (const Observation& o : observations) used[o.track] = true;
  result.points = static_cast<int>(std::count(used.begin(), used.end(), true));
  result.views = r.registered();
  for (size_t v = 0; v < views; ++v)
    if (r.camera_from_world[v])
      r.camera_from_world[v] =
          SE3(expRotation(Eigen::Vector3d(s.rotation[v][0], s.rotation[v][1], s.rotation[v][2])),
              Eigen::Vector3d(s.translation[v][0], s.translation[v][1], s.translation[v][2]));
  for (size_t t = 0; t < tracks.tracks.size(); ++t)
    if (r.points[t]) r.points[t] = Eigen::Vector3d(s.point[t][0], s.point[t][1], s.point[t][2]);
  return result;
}

}  // namespace semap::slam

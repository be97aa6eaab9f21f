// Trajectory accuracy as the TUM benchmark and evo measure it: poses associated by
// timestamp, the estimate aligned to the ground truth (Sim3 by Umeyama for monocular maps,
// whose scale is arbitrary; SE3; or none), then the absolute trajectory error (ATE) of the
// positions and the relative pose error (RPE) between frames `rpe_delta` apart.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/transform.h"
#include "eval/trajectory_io.h"

namespace semap::eval {

enum class Alignment { None, SE3, Sim3 };
Alignment alignmentFromName(const std::string& name);  // "none" | "se3" | "sim3"
const char* alignmentName(Alignment alignment);

// The similarity `to_from_from` minimising sum |to_i - T * from_i|^2 (Umeyama 1991);
// with_scale = false fixes the scale at 1. Needs at least 3 non-collinear points for a
// unique rotation; throws std::invalid_argument for fewer than 2 or differing counts.
Sim3 umeyamaAlignment(const std::vector<Eigen::Vector3d>& from,
                      const std::vector<Eigen::Vector3d>& to, bool with_scale);

// Index pairs (estimate, ground truth) whose timestamps differ by at most `max_dt_s`, each
// ground-truth pose used once, matched greedily by closeness, returned in estimate order.
std::vector<std::pair<size_t, size_t>> associate(const std::vector<TimedPose>& estimate,
                                                 const std::vector<TimedPose>& ground_truth,
                                                 double max_dt_s);

struct TrajectoryErrorOptions {  // not JSON: `eval traj`'s flags
  Alignment alignment = Alignment::Sim3;
  double max_dt_s = 0.02;  // association tolerance (TUM's tools use 20 ms)
  int rpe_delta = 1;       // RPE between associated poses this many apart
};

struct TrajectoryError {
  size_t pairs = 0;
  Alignment alignment = Alignment::Sim3;
  Sim3 gt_from_estimate;  // the alignment applied
  double ate_rmse_m = 0;  // root mean square position error after alignment
  double ate_mean_m = 0;
  double ate_median_m = 0;
  double ate_max_m = 0;
  double rpe_translation_rmse_m = 0;
  double rpe_rotation_mean_deg = 0;
  double ground_truth_length_m = 0;  // path length of the associated ground truth

  nlohmann::json toJson() const;
};

// Throws std::invalid_argument when fewer than 3 poses can be associated.
TrajectoryError evaluateTrajectory(const std::vector<TimedPose>& estimate,
                                   const std::vector<TimedPose>& ground_truth,
                                   const TrajectoryErrorOptions& options = {});

}  // namespace semap::eval

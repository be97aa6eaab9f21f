#include "slam/map_optimiser.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "core/log.h"

namespace semap::slam {
namespace {

double degrees(double radians) { return radians * 180.0 / std::numbers::pi; }

Eigen::Vector3d opticalAxis(const Sim3& world_from_keyframe) {
  return world_from_keyframe.rotation() * Eigen::Vector3d::UnitZ();
}

// Earlier keyframes near the new one at `world_from_new`, nearest first: at least
// options.loop_min_separation keyframes older, within loop_distance scene depths (in the new
// keyframe's units: the world may have drifted in scale) and loop_angle_deg of its view.
std::vector<int> loopCandidates(const std::map<int, KeyframePose>& poses, const Keyframe& keyframe,
                                const Sim3& world_from_new, const MapOptimiserOptions& options) {
  const double depth = 1.0 / keyframe.reference->mean_idepth;
  std::vector<std::pair<double, int>> candidates;
  for (const auto& [id, pose] : poses) {
    if (id > keyframe.id - options.loop_min_separation) continue;
    const Sim3& w = pose.world_from_keyframe;
    const double distance =
        (w.translation() - world_from_new.translation()).norm() / world_from_new.scale();
    const double angle =
        degrees(std::acos(std::clamp(opticalAxis(w).dot(opticalAxis(world_from_new)), -1.0, 1.0)));
    if (distance < options.loop_distance * depth && angle < options.loop_angle_deg)
      candidates.emplace_back(distance, id);
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<int> ids;
  for (size_t c = 0; c < candidates.size() && static_cast<int>(c) < options.loop_candidates; ++c)
    ids.push_back(candidates[c].second);
  return ids;
}

void logOdometryRefinement(int keyframe, const Sim3& guess, const Sim3Result& r) {
  if (!log::enabled(log::Level::Debug)) return;
  const Sim3 change = guess.inverse() * r.b_from_a;
  log::debug("graph", "keyframe " + std::to_string(keyframe) + " to parent: quality " +
                          std::to_string(r.photometric_quality) + "/" +
                          std::to_string(r.depth_quality) + ", change from tracking " +
                          std::to_string(degrees(rotationAngle(change.rotation()))) + " deg, " +
                          std::to_string(change.translation().norm()) + ", scale " +
                          std::to_string(change.scale()));
}

// Optimises every pose of the graph (the first one held) and returns them all, revised.
std::vector<KeyframePose> optimiseAll(std::map<int, KeyframePose>& poses,
                                      const std::vector<PoseGraphEdge>& edges, int first,
                                      int iterations) {
  std::map<int, Sim3> values;
  for (const auto& [id, pose] : poses) values[id] = pose.world_from_keyframe;
  optimisePoseGraph(values, edges, first, iterations);
  std::vector<KeyframePose> changed;
  for (auto& [id, pose] : poses) {
    pose.world_from_keyframe = values[id];
    ++pose.revision;
    changed.push_back(pose);
  }
  return changed;
}

}  // namespace

void MapOptimiser::reset() {
  std::lock_guard lock(mutex_);
  keyframes_.clear();
  poses_.clear();
  edges_.clear();
  stats_ = {};
  first_ = -1;
}

bool MapOptimiser::accept(const Sim3Result& r, const Sim3& guess, double depth) const {
  if (!r.valid || r.photometric_quality < options_.min_photometric_quality ||
      r.depth_quality < options_.min_depth_quality)
    return false;
  // Tracking chained frame to frame is already good locally: an alignment that disagrees
  // with it by more than a small correction converged to a wrong minimum.
  const Sim3 change = guess.inverse() * r.b_from_a;
  return degrees(rotationAngle(change.rotation())) <= options_.max_correction_deg &&
         change.translation().norm() <= options_.max_correction_translation * depth &&
         std::abs(std::log(change.scale())) <= options_.max_correction_log_scale;
}

bool MapOptimiser::alignReciprocal(const Keyframe& a, const Keyframe& b, const Sim3& guess_a_from_b,
                                   Sim3* a_from_b) const {
  const Sim3Result forward = trackSim3(*b.reference, *a.reference, guess_a_from_b, options_.sim3);
  const Sim3Result backward =
      trackSim3(*a.reference, *b.reference, guess_a_from_b.inverse(), options_.sim3);
  auto good = [&](const Sim3Result& r) {
    return r.valid && r.photometric_quality >= options_.min_photometric_quality &&
           r.depth_quality >= options_.min_depth_quality;
  };
  const Sim3 loop = forward.b_from_a * backward.b_from_a;  // a_from_b * b_from_a
  const double depth = 1.0 / a.reference->mean_idepth;
  if (log::enabled(log::Level::Debug)) {
    const Sim3 correction = guess_a_from_b.inverse() * forward.b_from_a;
    log::debug("graph", "align keyframes " + std::to_string(a.id) + " and " + std::to_string(b.id) +
                            ": quality " + std::to_string(forward.photometric_quality) + "/" +
                            std::to_string(forward.depth_quality) + " and " +
                            std::to_string(backward.photometric_quality) + "/" +
                            std::to_string(backward.depth_quality) + ", both ways " +
                            std::to_string(degrees(rotationAngle(loop.rotation()))) + " deg " +
                            std::to_string(loop.translation().norm() / depth) + " depths " +
                            std::to_string(std::log(loop.scale())) + " log scale; correction " +
                            std::to_string(degrees(rotationAngle(correction.rotation()))) +
                            " deg " + std::to_string(correction.translation().norm() / depth) +
                            " depths");
  }
  if (!good(forward) || !good(backward)) return false;
  if (degrees(rotationAngle(loop.rotation())) > options_.reciprocal_rotation_deg ||
      loop.translation().norm() > options_.reciprocal_translation * depth ||
      std::abs(std::log(loop.scale())) > options_.reciprocal_log_scale)
    return false;
  *a_from_b = forward.b_from_a;
  return true;
}

std::optional<Sim3> MapOptimiser::bundleAdjust(const Keyframe& keyframe,
                                               const Sim3& parent_from_new,
                                               const std::map<int, KeyframePose>& poses,
                                               const std::map<int, KeyframePtr>& keyframes) const {
  const Sim3& world_from_parent = poses.at(keyframe.parent).world_from_keyframe;
  const BundleKeyframe newest{&keyframe, world_from_parent * parent_from_new};
  std::vector<BundleKeyframe> fixed;
  for (int id = keyframe.parent;
       static_cast<int>(fixed.size()) + 1 < options_.bundle_window && keyframes.count(id);
       id = keyframes.at(id)->parent)
    fixed.push_back({keyframes.at(id).get(), poses.at(id).world_from_keyframe});
  const WindowBundleResult r = adjustNewestKeyframe(newest, fixed, options_.bundle);
  if (!r.valid) return std::nullopt;
  const Sim3 adjusted = world_from_parent.inverse() * r.world_from_keyframe;
  const Sim3 change = parent_from_new.inverse() * adjusted;
  const double depth = 1.0 / keyframes.at(keyframe.parent)->reference->mean_idepth;
  const double rotation_deg = degrees(rotationAngle(change.rotation()));
  const double translation = change.translation().norm() / depth;
  if (log::enabled(log::Level::Debug))
    log::debug("graph", "bundle for keyframe " + std::to_string(keyframe.id) + ": " +
                            std::to_string(r.residual_blocks) + " residual blocks, cost " +
                            std::to_string(r.initial_cost) + " -> " + std::to_string(r.final_cost) +
                            "; moved " + std::to_string(rotation_deg) + " deg, " +
                            std::to_string(translation) + " depths, scale " +
                            std::to_string(change.scale()));
  const WindowBundleOptions& b = options_.bundle;
  if (rotation_deg > b.max_correction_deg || translation > b.max_correction_translation ||
      std::abs(std::log(change.scale())) > b.max_correction_log_scale)
    return std::nullopt;
  return adjusted;
}

std::vector<KeyframePose> MapOptimiser::addKeyframe(const KeyframePtr& keyframe) {
  // Alignment is slow and reads only immutable keyframes: do it without the lock.
  std::map<int, KeyframePose> poses;
  std::map<int, KeyframePtr> keyframes;
  {
    std::lock_guard lock(mutex_);
    poses = poses_;
    keyframes = keyframes_;
  }
  std::vector<PoseGraphEdge> new_edges;
  Sim3 world_from_new(keyframe->raw_world_from_keyframe);
  bool adjusted = false;  // placed by the window bundle adjustment
  const auto parent = keyframes.find(keyframe->parent);
  if (parent != keyframes.end()) {
    // Odometry edge: the tracker's relative pose, optionally refined by Sim3 alignment, then
    // placed by the window bundle adjustment.
    const Sim3 guess(keyframe->parent_from_keyframe);
    Sim3 parent_from_new = guess;
    const double depth = 1.0 / parent->second->reference->mean_idepth;
    if (options_.refine_odometry) {
      const Sim3Result r =
          trackSim3(*keyframe->reference, *parent->second->reference, guess, options_.sim3);
      if (accept(r, guess, depth)) parent_from_new = r.b_from_a;
      logOdometryRefinement(keyframe->id, guess, r);
    }
    if (const auto b = bundleAdjust(*keyframe, parent_from_new, poses, keyframes)) {
      parent_from_new = *b;
      adjusted = true;
    }
    PoseGraphEdge edge{keyframe->parent, keyframe->id, parent_from_new};
    edge.sigma_translation *= depth;
    new_edges.push_back(edge);
    world_from_new = poses.at(keyframe->parent).world_from_keyframe * parent_from_new;
  }

  // An edge from an earlier keyframe, if the alignment both ways agrees.
  // With `feature_guess` the alignment starts from the ORB + PnP estimate where there is
  // one, and from the chained poses if that fails.
  auto addVerifiedEdge = [&](int id, bool feature_guess) {
    const Sim3 chained = poses.at(id).world_from_keyframe.inverse() * world_from_new;
    Sim3 old_from_new;
    bool verified = false;
    if (feature_guess) {
      const FeatureAlignment f = alignByFeatures(*keyframe, *keyframes.at(id), options_.features);
      if (log::enabled(log::Level::Debug))
        log::debug("graph", "features of keyframes " + std::to_string(keyframe->id) + " in " +
                                std::to_string(id) + ": " + std::to_string(f.inliers) + " of " +
                                std::to_string(f.matches) + " matches");
      verified =
          f.valid && alignReciprocal(*keyframes.at(id), *keyframe, f.b_from_a, &old_from_new);
    }
    if (!verified) verified = alignReciprocal(*keyframes.at(id), *keyframe, chained, &old_from_new);
    if (!verified) return false;
    PoseGraphEdge edge{id, keyframe->id, old_from_new};
    edge.sigma_translation *= 1.0 / keyframes.at(id)->reference->mean_idepth;
    new_edges.push_back(edge);
    return true;
  };

  // Loop closure: earlier keyframes near the new one, nearest first.
  int closures = 0, attempts = 0;
  if (options_.loop_closure && parent != keyframes.end())
    for (const int id : loopCandidates(poses, *keyframe, world_from_new, options_)) {
      ++attempts;
      if (addVerifiedEdge(id, options_.loop_feature_guess)) ++closures;
    }

  // Neighbour edges: the keyframes just before the parent, aligned and verified the same
  // way, so that each pose is held by more than one tracked chain.
  int neighbours = 0;
  if (parent != keyframes.end()) {
    for (int id = keyframe->parent - 1;
         id >= keyframe->parent - options_.neighbour_edges && id >= 0; --id) {
      if (keyframes.count(id) && addVerifiedEdge(id, false)) ++neighbours;
    }
  }

  {
    std::lock_guard lock(mutex_);
    keyframes_[keyframe->id] = keyframe;
    poses_[keyframe->id] = {keyframe->id, world_from_new, 0};
    if (first_ < 0) first_ = keyframe->id;
    edges_.insert(edges_.end(), new_edges.begin(), new_edges.end());
    ++stats_.keyframes;
    stats_.edges = static_cast<int>(edges_.size());
    stats_.loop_attempts += attempts;
    stats_.loop_closures += closures;
    stats_.neighbour_edges += neighbours;
    if (adjusted) ++stats_.bundle_adjustments;
    if (closures == 0 && neighbours == 0) return {poses_[keyframe->id]};
    ++stats_.optimisations;
  }
  return solvePoseGraph();
}

// On copies, without the lock, so that readers of the poses do not wait for Ceres; only the
// thread that adds keyframes changes the map, so nothing moves meanwhile.
std::vector<KeyframePose> MapOptimiser::solvePoseGraph() {
  std::map<int, KeyframePose> poses;
  std::vector<PoseGraphEdge> edges;
  int first = -1;
  {
    std::lock_guard lock(mutex_);
    poses = poses_, edges = edges_, first = first_;
  }
  std::vector<KeyframePose> changed = optimiseAll(poses, edges, first, options_.max_iterations);
  std::lock_guard lock(mutex_);
  poses_ = std::move(poses);
  return changed;
}

std::vector<KeyframePose> MapOptimiser::poses() const {
  std::lock_guard lock(mutex_);
  std::vector<KeyframePose> out;
  for (const auto& [id, pose] : poses_) out.push_back(pose);
  return out;
}

bool MapOptimiser::hasKeyframe(int id) const {
  std::lock_guard lock(mutex_);
  return poses_.count(id) > 0;
}

Sim3 MapOptimiser::worldFromKeyframe(int id) const {
  std::lock_guard lock(mutex_);
  return poses_.at(id).world_from_keyframe;
}

OptimiserStats MapOptimiser::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace semap::slam

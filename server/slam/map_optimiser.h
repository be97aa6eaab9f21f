// The keyframe graph (the paper's map optimisation process): each finalised keyframe gets a
// Sim3 edge to its parent (the tracker's relative pose, optionally refined by direct Sim3
// alignment, then by a photometric bundle adjustment over its last few ancestors), loop closure
// edges to earlier keyframes nearby (aligned both ways and kept only if the two agree), and a Sim3
// pose-graph optimisation whenever a loop closes. Poses carry revisions.
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include "slam/feature_alignment.h"
#include "slam/keyframe.h"
#include "slam/pose_graph.h"
#include "slam/sim3_tracker.h"
#include "slam/window_bundle_adjustment.h"

namespace semap::slam {

struct MapOptimiserOptions {
  bool loop_closure = true;
  Sim3TrackerOptions sim3;
  // Loop candidates: centres closer than this many mean scene depths of the new keyframe,
  // optical axes within loop_angle_deg, at least loop_min_separation keyframes apart.
  double loop_distance = 0.6;
  double loop_angle_deg = 40;
  int loop_min_separation = 8;
  int loop_candidates = 3;  // tried per keyframe, nearest first
  // Loop candidates start the direct alignment from an ORB + PnP estimate where one is
  // found, and from the pose graph's (drifted) relative pose where none is or it fails.
  bool loop_feature_guess = true;
  FeatureAlignmentOptions features;
  // Keyframes before the parent also aligned to each new keyframe (0 = odometry only).
  // Off: on the synthetic handheld sequence two neighbour edges gave 0.90 % ATE over 150
  // frames against 0.69 % without, and no gain over 300 (one edge, seeds 1-8: mean 1.52 %
  // against 1.43 %).
  int neighbour_edges = 0;
  // An alignment is accepted with these shares of good residuals.
  float min_photometric_quality = 0.6f;
  float min_depth_quality = 0.5f;
  // Reciprocal check: a_from_b * b_from_a must be within these of the identity.
  double reciprocal_rotation_deg = 1.5;
  double reciprocal_translation = 0.03;  // in mean scene depths
  double reciprocal_log_scale = 0.03;
  // Odometry edges: the tracker's pose of the keyframe relative to its parent (scale 1), or,
  // refined, LSD-SLAM's direct Sim3 alignment of the two keyframes started from it. Off:
  // chaining every frame's tracking measures the relative pose better than aligning two
  // keyframes' semi-dense maps (docs/notes/slam.md has the figures).
  bool refine_odometry = false;
  // A refining alignment may correct the tracker's relative pose by at most this much
  // (rotation, translation in the parent's mean scene depths, log scale); beyond, the
  // tracker's pose with scale 1 is the edge.
  double max_correction_deg = 1.0;
  double max_correction_translation = 0.03;
  double max_correction_log_scale = 0.05;
  int max_iterations = 50;  // Ceres, per optimisation
  // Each new keyframe is placed by a photometric bundle adjustment against its last
  // `bundle_window - 1` ancestors (0 = off: the odometry edge is the tracker's pose): the
  // window holds the keyframe against several views, not only its parent. Window sizes of 3
  // to 7 measure alike; 5 is the middle (docs/notes/slam.md).
  int bundle_window = 5;
  WindowBundleOptions bundle;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("loop_closure", self.loop_closure);
    visit("sim3", self.sim3);
    visit("loop_distance", self.loop_distance);
    visit("loop_angle_deg", self.loop_angle_deg);
    visit("loop_min_separation", self.loop_min_separation);
    visit("loop_candidates", self.loop_candidates);
    visit("loop_feature_guess", self.loop_feature_guess);
    visit("features", self.features);
    visit("neighbour_edges", self.neighbour_edges);
    visit("min_photometric_quality", self.min_photometric_quality);
    visit("min_depth_quality", self.min_depth_quality);
    visit("reciprocal_rotation_deg", self.reciprocal_rotation_deg);
    visit("reciprocal_translation", self.reciprocal_translation);
    visit("reciprocal_log_scale", self.reciprocal_log_scale);
    visit("refine_odometry", self.refine_odometry);
    visit("max_correction_deg", self.max_correction_deg);
    visit("max_correction_translation", self.max_correction_translation);
    visit("max_correction_log_scale", self.max_correction_log_scale);
    visit("max_iterations", self.max_iterations);
    visit("bundle_window", self.bundle_window);
    visit("bundle", self.bundle);
  }
};

struct OptimiserStats {
  int keyframes = 0;
  int edges = 0;
  int loop_closures = 0;
  int loop_attempts = 0;
  int neighbour_edges = 0;
  int optimisations = 0;
  int bundle_adjustments = 0;  // keyframes placed by the window bundle adjustment
};

class MapOptimiser {
 public:
  explicit MapOptimiser(const MapOptimiserOptions& options) : options_(options) {}

  // Adds a finalised keyframe (its parent must have been added before, unless it is the
  // first) with its constraints; optimises when a loop closed. Returns the keyframes whose
  // poses changed (their new revision). addKeyframe and reset come from one thread at a
  // time; the slow parts (alignment, bundle, pose graph) run without the readers' lock.
  std::vector<KeyframePose> addKeyframe(const KeyframePtr& keyframe);
  void reset();

  // Thread-safe readers.
  std::vector<KeyframePose> poses() const;
  bool hasKeyframe(int id) const;
  Sim3 worldFromKeyframe(int id) const;
  OptimiserStats stats() const;

 private:
  // Optimises every pose over every edge; returns the poses (all of them, new revisions).
  std::vector<KeyframePose> solvePoseGraph();
  bool accept(const Sim3Result& result, const Sim3& guess, double depth) const;
  // The new keyframe's parent_from_keyframe from the window bundle adjustment, or nullopt
  // where the window is too short or the solve failed or moved it implausibly far.
  std::optional<Sim3> bundleAdjust(const Keyframe& keyframe, const Sim3& parent_from_new,
                                   const std::map<int, KeyframePose>& poses,
                                   const std::map<int, KeyframePtr>& keyframes) const;
  bool alignReciprocal(const Keyframe& a, const Keyframe& b, const Sim3& guess_a_from_b,
                       Sim3* a_from_b) const;

  MapOptimiserOptions options_;
  mutable std::mutex mutex_;  // guards everything below
  std::map<int, KeyframePtr> keyframes_;
  std::map<int, KeyframePose> poses_;
  std::vector<PoseGraphEdge> edges_;
  OptimiserStats stats_;
  int first_ = -1;
};

}  // namespace semap::slam

// Photometric bundle adjustment over a window of keyframes (after DSO) that places the
// newest one: points of every keyframe in the window, with their inverse depths free, are
// compared in intensity with where they land in the window's other keyframes, and the newest
// keyframe's pose is solved against that multi-view structure, the older poses held. Its
// scale (its map's units against the window's) comes out of the same solve, so the chain's
// scale is held by several keyframes, not by the parent alone.
#pragma once

#include <vector>

#include "core/transform.h"
#include "slam/keyframe.h"

namespace semap::slam {

struct WindowBundleOptions {
  // Pyramid levels solved, coarse to fine (3: 1/8 size, 1: 1/2 size). From 0.5 degrees,
  // 1.5 cm and 5 % of scale off (the test's start), level 1 alone ends 0.96 degrees off, from
  // level 2 0.14, from level 3 0.03 degrees; from 1 degree off, from level 3 0.11.
  int coarsest_level = 3;
  int level = 1;
  // Points per keyframe, one per cell x cell pixels (on the finest level; on coarser ones the
  // cell shrinks with the image), the most certain first.
  int points_per_keyframe = 600;
  int cell = 8;
  float max_variance = 0.01f;        // of a point's inverse depth, relative to its value squared
  double huber = 9;                  // grey levels: residual noise plus small brightness changes
  double max_initial_residual = 40;  // grey levels: beyond, the view is occluded or off
  // Ceres iterations per level. 8 and 15 gave the same mean ATE over the eight handheld
  // seeds (1.23, 1.24 %); 8 costs 0.4 s per keyframe here against 0.6-0.7 s. Halving the
  // points instead (300 per keyframe) raised it to 1.42 %.
  int iterations = 8;
  // The adjustment may move the tracker's pose of the keyframe at most this much (rotation,
  // translation in the parent's mean scene depths, log scale); beyond, it found a wrong
  // minimum. Its scale corrections are real ones: where the map's depth scale jumps between
  // keyframes (true over estimated median depth 3.10 -> 2.69, 2.87 -> 4.38 on the 640 x 480
  // handheld seed 1) it measures 0.85 and 1.18, which a bound of 0.15 refused. These bounds
  // against 2 degrees, 0.05 depths and 0.15: mean ATE 2.49 -> 2.09 % over the handheld seeds
  // 1-16, lower on 12 (docs/notes/slam.md); unbounded, 2.52 % on seeds 1-8.
  double max_correction_deg = 6.0;
  double max_correction_translation = 0.15;
  double max_correction_log_scale = 0.4;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("coarsest_level", self.coarsest_level);
    visit("level", self.level);
    visit("points_per_keyframe", self.points_per_keyframe);
    visit("cell", self.cell);
    visit("max_variance", self.max_variance);
    visit("huber", self.huber);
    visit("max_initial_residual", self.max_initial_residual);
    visit("iterations", self.iterations);
    visit("max_correction_deg", self.max_correction_deg);
    visit("max_correction_translation", self.max_correction_translation);
    visit("max_correction_log_scale", self.max_correction_log_scale);
  }
};

struct BundleKeyframe {
  const Keyframe* keyframe = nullptr;
  Sim3 world_from_keyframe;
};

struct WindowBundleResult {
  bool valid = false;
  Sim3 world_from_keyframe;  // the newest keyframe's, adjusted
  int residual_blocks = 0;   // point-in-keyframe comparisons on the finest level
  double initial_cost = 0, final_cost = 0;
};

// Adjusts `newest` (its pose the starting point) against the `fixed` keyframes (at least
// two: one alone cannot say how far the newest is from it).
WindowBundleResult adjustNewestKeyframe(const BundleKeyframe& newest,
                                        const std::vector<BundleKeyframe>& fixed,
                                        const WindowBundleOptions& options);

}  // namespace semap::slam

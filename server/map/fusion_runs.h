// The map's points as runs for label fusion: consecutive points of one keyframe, at most
// kRunPoints of them, each with its bounding box in the keyframe's frame. Fusion tests a
// run's box against the observer's view before the GPU tests its points (shaders/
// fuse_labels.comp), so the points a keyframe cannot see cost nothing: on lavapipe a
// rejected point costs as much as a fused one (every lane runs every instruction).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/camera.h"
#include "gpu/ops/fusion.h"

namespace semap::map {

struct MapPoint;

// Points per run: a few image rows of a keyframe's points, whose box hugs the surface they
// lie on. On the 1.6 M-point fusion benchmark 256 culls no more than 1024 (its visible runs
// merge across the gaps), and 1024 keeps the host's list four times shorter.
inline constexpr uint32_t kRunPoints = 1024;

// Culled points between two visible runs of one keyframe that are fused anyway, to keep the
// two in one dispatch: on lavapipe a dispatch costs about as much as testing 4000 points.
inline constexpr uint32_t kMergeGap = 4096;

struct PointRun {
  uint32_t block = 0;  // the map block holding the run
  uint32_t first = 0;  // its first point within the block
  uint32_t count = 0;
  uint32_t keyframe = 0;
  Eigen::AlignedBox3f box;  // of its points, in the keyframe's frame
  bool dynamic = false;     // its points are dynamic: fused by their own keyframe only
};

// Appends the runs of `points`, which start at point `first` of `block`.
void appendRuns(std::vector<PointRun>& runs, uint32_t block, uint32_t first,
                std::span<const MapPoint> points);

// False only when no point of `box` (keyframe frame) can be fused by the camera: the whole
// box lies behind its near plane or beyond one side of its image, by a pixel's margin and a
// relative one for float rounding, so that culling never changes what fusion computes.
// `observer_from_keyframe` maps keyframe coordinates to the observer's camera.
bool mayBeSeen(const Eigen::AlignedBox3f& box,
               const Eigen::Matrix<double, 3, 4>& observer_from_keyframe,
               const PinholeCamera& camera, double near);

// observer_from_keyframe of a keyframe, or null when it has no pose.
using KeyframeTransform = std::function<const Eigen::Matrix<double, 3, 4>*(uint32_t keyframe)>;

// What one fusion by keyframe `observer` dispatches: per block (`blocks` of `block_points`),
// the runs of `runs` from global point `first_point` on whose keyframes have a transform,
// that the camera may see and that are not dynamic runs of another keyframe, with the
// transforms in float. Visible runs of one keyframe are merged into one
// across culled gaps of at most kMergeGap points of that keyframe. `tested`, when given,
// receives the points dispatched.
std::vector<std::vector<gpu::FusionRun>> visibleRuns(std::span<const PointRun> runs, size_t blocks,
                                                     uint64_t block_points, uint64_t first_point,
                                                     const KeyframeTransform& transform,
                                                     const PinholeCamera& camera, double near,
                                                     uint32_t observer, uint64_t* tested = nullptr);

}  // namespace semap::map

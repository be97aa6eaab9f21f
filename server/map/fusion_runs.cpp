#include "map/fusion_runs.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "map/gpu_semantic_map.h"

namespace semap::map {
namespace {

// Bound on the GPU's rounding, relative to the size of the terms: it transforms and
// projects in float (a few operations of 6e-8 each, and a matrix rounded to float), the
// host in double.
constexpr double kRelativeMargin = 1e-5;

}  // namespace

void appendRuns(std::vector<PointRun>& runs, uint32_t block, uint32_t first,
                std::span<const MapPoint> points) {
  for (size_t i = 0; i < points.size(); ++i) {
    const MapPoint& p = points[i];
    const auto at = static_cast<uint32_t>(first + i);
    const bool extends = !runs.empty() && runs.back().block == block &&
                         runs.back().keyframe == p.keyframe &&
                         runs.back().first + runs.back().count == at &&
                         runs.back().count < kRunPoints && runs.back().dynamic == p.dynamic;
    if (!extends) runs.push_back({block, at, 0, p.keyframe, Eigen::AlignedBox3f(), p.dynamic});
    runs.back().count += 1;
    runs.back().box.extend(p.position);
  }
}

bool mayBeSeen(const Eigen::AlignedBox3f& box,
               const Eigen::Matrix<double, 3, 4>& observer_from_keyframe, const PinholeCamera& c,
               double near) {
  if (box.isEmpty()) return false;
  // The corners in the observer's camera, and how far rounding could move any point of the
  // box there. The box's image is a parallelepiped, convex: when all its corners lie in a
  // half-space that fusion rejects (by that margin), all its points do.
  const Eigen::Matrix3d rotation = observer_from_keyframe.leftCols<3>();
  const Eigen::Vector3d translation = observer_from_keyframe.col(3);
  std::array<Eigen::Vector3d, 8> corners;
  double error = 0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d x =
        box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(k)).cast<double>();
    corners[k] = rotation * x + translation;
    error =
        std::max(error, (rotation.cwiseAbs() * x.cwiseAbs() + translation.cwiseAbs()).maxCoeff());
  }
  error *= kRelativeMargin;
  // Rejected: a x + b y + c z + d < 0 at every corner, rounding included.
  auto rejects = [&](double a, double b, double cz, double d) {
    const double bound = (std::abs(a) + std::abs(b) + std::abs(cz)) * error;
    return std::all_of(corners.begin(), corners.end(), [&](const Eigen::Vector3d& p) {
      return a * p.x() + b * p.y() + cz * p.z() + d + bound < 0;
    });
  };
  // Pixel u covers [u - 0.5, u + 0.5): a point in front lands left of the image when
  // fx x + (cx + 0.5) z < 0 and right of it when fx x + (cx + 0.5 - width) z >= 0. One
  // pixel of margin either way, and the same for y.
  const double left = c.cx + 0.5 + 1, right = c.cx + 0.5 - c.width - 1;
  const double top = c.cy + 0.5 + 1, bottom = c.cy + 0.5 - c.height - 1;
  return !(rejects(0, 0, 1, -near) || rejects(c.fx, 0, left, 0) || rejects(-c.fx, 0, -right, 0) ||
           rejects(0, c.fy, top, 0) || rejects(0, -c.fy, -bottom, 0));
}

std::vector<std::vector<gpu::FusionRun>> visibleRuns(std::span<const PointRun> runs, size_t blocks,
                                                     uint64_t block_points, uint64_t first_point,
                                                     const KeyframeTransform& transform,
                                                     const PinholeCamera& camera, double near,
                                                     uint32_t observer, uint64_t* tested) {
  std::vector<std::vector<gpu::FusionRun>> lists(blocks);
  // Per block: the keyframe of its last listed run, and whether every point since that run
  // is of the same keyframe (only then can a later run be merged into it).
  std::vector<uint32_t> listed_keyframe(blocks);
  std::vector<bool> mergeable(blocks, false);
  uint64_t dispatched = 0;
  for (const PointRun& run : runs) {
    if (run.keyframe != listed_keyframe[run.block]) mergeable[run.block] = false;
    const uint64_t start = run.block * block_points + run.first;
    if (start + run.count <= first_point) continue;
    // A dynamic run breaks a merge too: the points between two merged runs are fused.
    if (run.dynamic && run.keyframe != observer) {
      mergeable[run.block] = false;
      continue;
    }
    const Eigen::Matrix<double, 3, 4>* t = transform(run.keyframe);
    if (t == nullptr || !mayBeSeen(run.box, *t, camera, near)) continue;
    const auto skip = static_cast<uint32_t>(start < first_point ? first_point - start : 0);
    const uint32_t first = run.first + skip, end = run.first + run.count;
    std::vector<gpu::FusionRun>& list = lists[run.block];
    if (mergeable[run.block] && first - (list.back().first + list.back().count) <= kMergeGap) {
      dispatched += end - (list.back().first + list.back().count);
      list.back().count = end - list.back().first;
      continue;
    }
    gpu::FusionRun fused{first, end - first, {}};
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 4; ++col)
        fused.observer_from_keyframe[4 * row + col] = static_cast<float>((*t)(row, col));
    list.push_back(fused);
    dispatched += end - first;
    listed_keyframe[run.block] = run.keyframe;
    mergeable[run.block] = true;
  }
  if (tested != nullptr) *tested = dispatched;
  return lists;
}

}  // namespace semap::map

// The part of a growing map that a CRF run must cover when only some points are new (the
// periodic schedule's "region that changed", docs/architecture.md §7): the new points, every point
// within one kernel reach of them — whose CRF labels the run replaces — and, around those,
// one more reach of context, so that every replaced label is computed with all its
// neighbours. Points farther away keep the labels of an earlier run: mean-field messages
// travel one reach per iteration, so this is an approximation of a whole-map run, exact for
// the new points' direct neighbourhoods only.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

namespace semap::map {

struct CrfRegion {
  std::vector<uint32_t> points;  // map indices the CRF runs over, ascending
  std::vector<bool> replace;     // per entry of `points`: its CRF label is replaced
};

// `world`: world positions, w = 0 for points without a pose (never in the region). Points from
// `first_new` on are the new ones; `reach` > 0 is the kernels' truncation radius (map units).
// Found on a grid of cells of edge `reach`: a point within `reach` of a new point lies in a
// cell next to that point's cell, so the replaced points are those in the new points' cells
// and their neighbours, the context those in the next ring (all within 3 sqrt(3) reach).
CrfRegion changedRegion(std::span<const Eigen::Vector4f> world, uint64_t first_new, double reach);

}  // namespace semap::map

// The 3-D dense CRF on the CPU: the reference the GPU path is tested against, and the exact
// O(N^2) mean-field used to judge the truncation on small inputs.
//
// Mean-field (Krähenbühl & Koltun 2011), all points updated in parallel from the previous Q,
// starting from Q = P (the fused probabilities):
//   Q_i(l) ∝ P_i(l) exp(-w1 sum_j k1(i,j) [1 - Q_j(l)] - w2 sum_j k2(i,j) sum_l' mu(l,l') Q_j(l'))
//   k_m(i,j) = exp(-|p_i - p_j|^2 / 2 theta_p,m^2 - |g_i - g_j|^2 / 2 theta_g,m^2),
// g = the normal (kernel 1) or the probability vector P (kernel 2), j != i. Kernel 1's term
// is its Potts compatibility written out (Q_j sums to 1).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "gpu/crf/crf_options.h"

namespace semap::gpu::crf {

struct CrfInput {
  int classes = 0;
  std::vector<Eigen::Vector3f> position;
  std::vector<Eigen::Vector3f> normal;  // unit, or zero where unknown
  std::vector<float> probability;       // classes per point, rows sum to 1
  size_t size() const { return position.size(); }
};

// A kernel's neighbour graph in CSR form: point i's neighbours are index[offset[i] ..
// offset[i+1]) with their kernel values (normalisation applied where it is per edge), in
// ascending index order.
struct NeighborGraph {
  std::vector<uint32_t> offset;  // size N + 1
  std::vector<uint32_t> index;
  std::vector<float> weight;
  std::vector<float> row_scale;  // per point: 1 / sum_j k(i, j) for "after", else 1
};

// Points binned into cubic cells: a cell's points are one run of `order` (by index).
struct CellGrid {
  double cell = 0;                      // edge length, map units
  std::vector<Eigen::Array3i> cell_of;  // per point
  std::vector<uint32_t> order;          // points sorted by cell key, then index
  std::unordered_map<int64_t, std::pair<uint32_t, uint32_t>> cells;  // key -> [begin, end)
  // 21 bits per axis (offset by 2^20), so cell coordinates within +-10^6 cells.
  static int64_t key(const Eigen::Array3i& cell);
};
CellGrid buildCellGrid(const std::vector<Eigen::Vector3f>& position, double cell);

// Kernel `kernel` (1 or 2) of `options` (bandwidths resolved) over `input`: neighbours within
// radius_sigmas * theta_p found through a hash grid of that cell size (every other point when
// radius_sigmas is 0), the max_neighbors strongest kept (ties to the lower index).
NeighborGraph buildNeighborGraph(const CrfInput& input, const CrfOptions& options, int kernel);

// Both kernels' graphs.
struct CrfGraph {
  NeighborGraph smoothness, semantic;
};

// Turns per-point candidate lists (kernel value, neighbour) into the graph: caps lists
// longer than max_neighbors (strongest or stratified), orders rows by neighbour index,
// applies the normalisation. Shared by the CPU and the GPU graph builders.
NeighborGraph finalizeGraph(std::vector<std::vector<std::pair<float, uint32_t>>>& lists,
                            const CrfOptions& options);

// Q after options.iterations updates over the two graphs; N x classes, rows sum to 1.
std::vector<float> meanField(const CrfInput& input, const CrfOptions& options,
                             const NeighborGraph& smoothness, const NeighborGraph& semantic);
std::vector<float> meanField(const CrfInput& input, const CrfOptions& options);

// The exact update with every j != i in double precision, O(N^2) per iteration: for small N.
// Honours options.normalization; ignores radius_sigmas and max_neighbors.
std::vector<double> meanFieldBruteForce(const CrfInput& input, const CrfOptions& options);

}  // namespace semap::gpu::crf

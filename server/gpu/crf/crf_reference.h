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
// offset[i+1]) with their kernel values (normalisation applied where it is per edge). Rows
// are in candidate order (cell_grid.h), or ascending index order without truncation and
// for "strongest".
struct NeighbourGraph {
  std::vector<uint32_t> offset;  // size N + 1
  std::vector<uint32_t> index;
  std::vector<float> weight;
  std::vector<float> row_scale;  // per point: 1 / sum_j k(i, j) for "after", else 1
};

// Kernel `kernel` (1 or 2) of `options` (bandwidths resolved) over `input`: the points within
// radius_sigmas * theta_p of each point (every other point when radius_sigmas is 0), capped
// to max_neighbours. Stratified: when a point has more candidates (cell_grid.h) than that,
// max_neighbours of them spread evenly in candidate order, those within the radius kept with
// their kernel value scaled by candidates / max_neighbours (an unbiased estimate of the sum
// over the radius, found without visiting the others). Strongest: the max_neighbours largest
// kernel values within the radius (ties to the lower index).
NeighbourGraph buildNeighbourGraph(const CrfInput& input, const CrfOptions& options, int kernel);

// Both kernels' graphs.
struct CrfGraph {
  NeighbourGraph smoothness, semantic;
};

// Turns per-point lists (kernel value, neighbour) into the graph: caps lists longer than
// max_neighbours — to the strongest, or stratified (lists of every other point in index
// order, as without a radius) — and applies the normalisation.
NeighbourGraph finalizeGraph(std::vector<std::vector<std::pair<float, uint32_t>>>& lists,
                             const CrfOptions& options);

// Sets a graph's row scales and, for "symmetric", its weights from its kernel values, as
// `normalisation` asks (every graph builder's last step).
void normaliseGraph(NeighbourGraph& g, Normalisation normalisation);

// Q after options.iterations updates over the two graphs; N x classes, rows sum to 1.
std::vector<float> meanField(const CrfInput& input, const CrfOptions& options,
                             const NeighbourGraph& smoothness, const NeighbourGraph& semantic);
std::vector<float> meanField(const CrfInput& input, const CrfOptions& options);

// The exact update with every j != i in double precision, O(N^2) per iteration: for small N.
// Honours options.normalisation; ignores radius_sigmas and max_neighbours.
std::vector<double> meanFieldBruteForce(const CrfInput& input, const CrfOptions& options);

}  // namespace semap::gpu::crf

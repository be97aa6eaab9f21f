#include "gpu/crf/crf_cpu.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/parallel.h"
#include "gpu/crf/cell_grid.h"

namespace semap::gpu::crf {
namespace {

const float* featureOf(const CrfInput& in, bool normals, size_t i) {
  return normals ? in.normal[i].data() : &in.probability[i * in.classes];
}

// What a kernel compares: the normals (kernel 1) or the probability vectors (kernel 2), and
// its two bandwidths as 1 / (2 theta^2).
struct Kernel {
  bool normals;
  float spatial, feature;
};

// Sampled candidates fetched together (see forEachNeighbour).
constexpr size_t kSampleBatch = 32;

// Calls visit(j, d2) for each of point i's sampled candidates j within the radius (d2: its
// squared distance), in row order; returns the row's weight scale (candidates / samples when
// sampled, else 1).
template <typename Visit>
float forEachNeighbour(const CrfInput& in, const CellGrid& grid, uint32_t keep, size_t i,
                       Visit&& visit) {
  const Eigen::Vector3f& p = in.position[i];
  const CandidateRanges ranges = candidateRanges(grid, p, i);
  const bool sampled = keep > 0 && ranges.total > keep;
  const float radius2 = grid.radius * grid.radius;
  // The radius test in float, written out as in the reference, so both keep the same
  // candidates.
  auto offer = [&](uint32_t e) {
    const uint32_t j = grid.order[e];
    if (j == i) return;
    const Eigen::Vector3f& q = in.position[j];
    const float ex = q.x() - p.x(), ey = q.y() - p.y(), ez = q.z() - p.z();
    const float d2 = ex * ex + ey * ey + ez * ez;
    if (d2 <= radius2) visit(j, d2);
  };
  // Samples are spread over the candidates, so each is a few cache misses: they are
  // collected a batch at a time and fetched together before any is tested.
  std::array<uint32_t, kSampleBatch> batch;
  size_t batched = 0;
  auto flush = [&] {
    for (size_t k = 0; k < batched; ++k) __builtin_prefetch(&in.position[grid.order[batch[k]]]);
    for (size_t k = 0; k < batched; ++k) offer(batch[k]);
    batched = 0;
  };
  forEachSampledCandidate(ranges, sampled ? keep : ranges.total, [&](uint32_t e) {
    batch[batched++] = e;
    if (batched == kSampleBatch) flush();
  });
  flush();
  return sampled ? static_cast<float>(static_cast<double>(ranges.total) / keep) : 1.0f;
}

// One block's rows, found before their place in the graph is known.
struct RowBlock {
  size_t begin = 0, end = 0;
  std::vector<uint32_t> index;
  std::vector<float> weight;
};

// Blocks per thread. parallelFor gives each thread a contiguous run of them, and each block
// holds at most its points x max_neighbours entries while its rows wait to be placed.
constexpr size_t kRowBlocksPerThread = 4;

// The graph in one pass over the candidates: each block's rows into its own buffers, then,
// with the rows' lengths summed, copied to where they stay.
void buildRows(const CrfInput& in, const CellGrid& grid, const Kernel& kernel, uint32_t keep,
               NeighbourGraph& g) {
  const size_t n = in.size();
  const size_t count =
      std::max<size_t>(1, std::thread::hardware_concurrency()) * kRowBlocksPerThread;
  std::vector<RowBlock> blocks(std::min(count, std::max<size_t>(n, 1)));
  for (size_t b = 0; b < blocks.size(); ++b) {
    blocks[b].begin = n * b / blocks.size();
    blocks[b].end = n * (b + 1) / blocks.size();
  }
  g.offset.assign(n + 1, 0);
  const int dims = kernel.normals ? 3 : in.classes;
  parallelFor(blocks.size(), [&](size_t first, size_t last) {
    for (size_t b = first; b < last; ++b) {
      RowBlock& block = blocks[b];
      if (keep > 0) {
        block.index.reserve((block.end - block.begin) * keep);
        block.weight.reserve((block.end - block.begin) * keep);
      }
      for (size_t i = block.begin; i < block.end; ++i) {
        const float* f = featureOf(in, kernel.normals, i);
        const size_t row = block.index.size();
        const float scale = forEachNeighbour(in, grid, keep, i, [&](uint32_t j, float d2) {
          const float* h = featureOf(in, kernel.normals, j);
          float f2 = 0;
          for (int c = 0; c < dims; ++c) f2 += (f[c] - h[c]) * (f[c] - h[c]);
          block.index.push_back(j);
          block.weight.push_back(std::exp(-d2 * kernel.spatial - f2 * kernel.feature));
        });
        for (size_t e = row; e < block.weight.size(); ++e) block.weight[e] *= scale;
        g.offset[i + 1] = static_cast<uint32_t>(block.index.size() - row);
      }
    }
  });
  for (size_t i = 0; i < n; ++i) g.offset[i + 1] += g.offset[i];
  g.index = std::vector<uint32_t>(g.offset[n]);
  g.weight = std::vector<float>(g.offset[n]);
  parallelFor(blocks.size(), [&](size_t first, size_t last) {
    for (size_t b = first; b < last; ++b) {
      RowBlock& block = blocks[b];
      std::copy(block.index.begin(), block.index.end(), g.index.begin() + g.offset[block.begin]);
      std::copy(block.weight.begin(), block.weight.end(), g.weight.begin() + g.offset[block.begin]);
      block = {};
    }
  });
}

}  // namespace

NeighbourGraph buildGraphCpu(const CrfInput& in, const CrfOptions& o, int kernel) {
  const double theta_p = kernel == 1 ? o.theta_pn : o.theta_ps;
  const double theta_g = kernel == 1 ? o.theta_n : o.theta_s;
  const double radius = o.radius_sigmas * theta_p;
  const bool strongest =
      o.neighbour_sampling == NeighbourSampling::Strongest && o.max_neighbours > 0;
  if (!(radius > 0) || strongest) return buildNeighbourGraph(in, o, kernel);
  const size_t n = in.size();
  if (in.classes < 1 || in.normal.size() != n || in.probability.size() != n * in.classes)
    throw std::invalid_argument("crf: inconsistent input sizes");
  const CellGrid grid = buildCellGrid(in.position, radius);
  const Kernel compared{kernel == 1, static_cast<float>(1 / (2 * theta_p * theta_p)),
                        static_cast<float>(1 / (2 * theta_g * theta_g))};
  NeighbourGraph g;
  buildRows(in, grid, compared, static_cast<uint32_t>(o.max_neighbours), g);
  normaliseGraph(g, o.normalisation);
  return g;
}

namespace {

// Q padded to a multiple of kLanes classes; the padding stays 0.
constexpr int kLanes = 8;

struct Iteration {
  const CrfOptions& options;
  const NeighbourGraph& smoothness;
  const NeighbourGraph& semantic;
  int classes;
  std::vector<float> log_p;    // N x stride
  std::vector<double> compat;  // classes x classes, row-major; empty for Potts
};

// Neighbours' rows of Q are fetched this many edges ahead (into the next point's row where
// this one ends): they are scattered over the map's Q, and waiting on each in turn is what
// the loop would otherwise spend its time on.
constexpr uint32_t kPrefetchDistance = 16;

// sum_j w_ij q_j over a row into f (S floats).
template <int S>
inline void gather(const NeighbourGraph& g, size_t i, const float* q, float* f) {
  for (int c = 0; c < S; ++c) f[c] = 0;
  const uint32_t end = g.offset[i + 1];
  const size_t edges = g.index.size();
  for (uint32_t e = g.offset[i]; e < end; ++e) {
    if (e + kPrefetchDistance < edges)
      __builtin_prefetch(q + size_t{g.index[e + kPrefetchDistance]} * S);
    const float w = g.weight[e];
    const float* qj = q + size_t{g.index[e]} * S;
    for (int c = 0; c < S; ++c) f[c] += w * qj[c];
  }
}

// One update of points [begin, end). Per class l the energy is
//   log P_i(l) - w1 r1 (s1 - f1(l)) - w2 r2 (s2 - f2(l))   (Potts; s = sum of the row's weights),
// and s1, s2 are the same for every l, so only log P + w1 r1 f1 + w2 r2 f2 is computed.
template <int S>
void update(const Iteration& it, size_t begin, size_t end, const float* q, float* next) {
  alignas(32) float f1[S], f2[S], energy[S];
  const int m = it.classes;
  const auto w1 = static_cast<float>(it.options.w1), w2 = static_cast<float>(it.options.w2);
  for (size_t i = begin; i < end; ++i) {
    gather<S>(it.smoothness, i, q, f1);
    gather<S>(it.semantic, i, q, f2);
    const float a1 = w1 * it.smoothness.row_scale[i], a2 = w2 * it.semantic.row_scale[i];
    const float* log_p = &it.log_p[i * S];
    if (it.compat.empty()) {
      for (int c = 0; c < S; ++c) energy[c] = log_p[c] + a1 * f1[c] + a2 * f2[c];
    } else {
      for (int l = 0; l < m; ++l) {
        double mu_f = 0;
        for (int k = 0; k < m; ++k) mu_f += it.compat[l * m + k] * f2[k];
        energy[l] = log_p[l] + a1 * f1[l] - a2 * static_cast<float>(mu_f);
      }
    }
    float best = energy[0];
    for (int l = 1; l < m; ++l) best = std::max(best, energy[l]);
    float sum = 0;
    float* out = next + i * S;
    for (int l = 0; l < m; ++l) sum += (out[l] = std::exp(energy[l] - best));
    const float inverse = 1 / sum;
    for (int l = 0; l < m; ++l) out[l] *= inverse;
  }
}

template <int S>
std::vector<float> iterate(const CrfInput& in, Iteration& it) {
  const size_t n = in.size();
  const int m = in.classes;
  // Rows start on cache lines (a row of 16 classes is one line), so a neighbour's row costs
  // one line fetch, not two.
  constexpr size_t kLine = 64 / sizeof(float);
  std::vector<float> q_storage(n * S + kLine), next_storage(n * S + kLine);
  auto aligned = [](std::vector<float>& v) {
    return reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(v.data()) + 63) & ~uintptr_t{63});
  };
  float *q = aligned(q_storage), *next = aligned(next_storage);
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) std::copy_n(&in.probability[i * m], m, &q[i * S]);
  });
  for (int k = 0; k < it.options.iterations; ++k) {
    parallelFor(n, [&](size_t begin, size_t end) { update<S>(it, begin, end, q, next); });
    std::swap(q, next);
  }
  // What the result does not need goes before the result takes its place.
  (q == aligned(q_storage) ? next_storage : q_storage) = std::vector<float>();
  it.log_p = std::vector<float>();
  std::vector<float> out(n * m);
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) std::copy_n(&q[i * S], m, &out[i * m]);
  });
  return out;
}

}  // namespace

std::vector<float> meanFieldCpu(const CrfInput& in, const CrfOptions& o,
                                const NeighbourGraph& smoothness, const NeighbourGraph& semantic) {
  const size_t n = in.size();
  const int m = in.classes;
  if (m < 1 || in.probability.size() != n * m || smoothness.offset.size() != n + 1 ||
      semantic.offset.size() != n + 1)
    throw std::invalid_argument("crf: inconsistent input or graph sizes");
  o.validate(m);
  const int stride = (m + kLanes - 1) / kLanes * kLanes;
  Iteration it{o, smoothness, semantic, m, std::vector<float>(n * stride), {}};
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i)
      for (int c = 0; c < m; ++c)
        it.log_p[i * stride + c] = std::log(std::max(in.probability[i * m + c], 1e-30f));
  });
  for (const auto& row : o.compat) it.compat.insert(it.compat.end(), row.begin(), row.end());
  switch (stride) {
    case 8:
      return iterate<8>(in, it);
    case 16:
      return iterate<16>(in, it);
    case 24:
      return iterate<24>(in, it);
    case 32:
      return iterate<32>(in, it);
    case 40:
      return iterate<40>(in, it);
    case 48:
      return iterate<48>(in, it);
    case 56:
      return iterate<56>(in, it);
    case 64:
      return iterate<64>(in, it);
    default:
      throw std::invalid_argument("crf: at most 64 classes");
  }
}

}  // namespace semap::gpu::crf

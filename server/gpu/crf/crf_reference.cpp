#include "gpu/crf/crf_reference.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/parallel.h"
#include "gpu/crf/cell_grid.h"

namespace semap::gpu::crf {
namespace {

struct KernelParams {
  double theta_p, theta_g, radius;
  bool normals;  // g = normal (kernel 1) or probability vector (kernel 2)
};

KernelParams paramsOf(const CrfOptions& o, int kernel) {
  const double theta_p = kernel == 1 ? o.theta_pn : o.theta_ps;
  return {theta_p, kernel == 1 ? o.theta_n : o.theta_s, o.radius_sigmas * theta_p, kernel == 1};
}

double featureDistance2(const CrfInput& in, const KernelParams& k, size_t i, size_t j) {
  if (k.normals) return (in.normal[i] - in.normal[j]).squaredNorm();
  double d = 0;
  const float* a = &in.probability[i * in.classes];
  const float* b = &in.probability[j * in.classes];
  for (int c = 0; c < in.classes; ++c) d += (a[c] - b[c]) * (a[c] - b[c]);
  return d;
}

double kernelValue(const CrfInput& in, const KernelParams& k, size_t i, size_t j) {
  const double dp = (in.position[i] - in.position[j]).cast<double>().squaredNorm();
  return std::exp(-dp / (2 * k.theta_p * k.theta_p) -
                  featureDistance2(in, k, i, j) / (2 * k.theta_g * k.theta_g));
}

void check(const CrfInput& in) {
  const size_t n = in.size();
  if (in.classes < 1 || in.normal.size() != n || in.probability.size() != n * in.classes)
    throw std::invalid_argument("crf: inconsistent input sizes");
}

}  // namespace

NeighbourGraph buildNeighbourGraph(const CrfInput& in, const CrfOptions& o, int kernel) {
  check(in);
  const KernelParams k = paramsOf(o, kernel);
  const size_t n = in.size();
  std::vector<std::vector<std::pair<float, uint32_t>>> lists(n);
  const auto keep = static_cast<uint32_t>(o.max_neighbours);
  const bool stratified = o.neighbour_sampling == NeighbourSampling::Stratified && keep > 0;
  if (k.radius > 0) {
    const CellGrid grid = buildCellGrid(in.position, k.radius);
    parallelFor(n, [&](size_t begin, size_t end) {
      for (size_t i = begin; i < end; ++i) {
        const Eigen::Vector3f& p = in.position[i];
        const CandidateRanges ranges = candidateRanges(grid, p, i);
        // Distances in float, written out, so the GPU graph (shaders/crf_graph.comp) keeps
        // exactly the same candidates.
        auto offer = [&](uint32_t j, double scale) {
          if (j == i) return;
          const float ex = in.position[j].x() - p.x(), ey = in.position[j].y() - p.y(),
                      ez = in.position[j].z() - p.z();
          if (ex * ex + ey * ey + ez * ez <= grid.radius * grid.radius)
            lists[i].emplace_back(static_cast<float>(kernelValue(in, k, i, j) * scale), j);
        };
        const bool sampled = stratified && ranges.total > keep;
        const double scale = sampled ? static_cast<double>(ranges.total) / keep : 1.0;
        forEachSampledCandidate(ranges, sampled ? keep : ranges.total,
                                [&](uint32_t e) { offer(grid.order[e], scale); });
      }
    });
  } else {
    parallelFor(n, [&](size_t begin, size_t end) {
      for (size_t i = begin; i < end; ++i)
        for (size_t j = 0; j < n; ++j)
          if (j != i)
            lists[i].emplace_back(static_cast<float>(kernelValue(in, k, i, j)),
                                  static_cast<uint32_t>(j));
    });
  }
  return finalizeGraph(lists, o);
}

NeighbourGraph finalizeGraph(std::vector<std::vector<std::pair<float, uint32_t>>>& lists,
                             const CrfOptions& o) {
  const size_t n = lists.size();
  const size_t keep = static_cast<size_t>(o.max_neighbours);
  const bool stratified = o.neighbour_sampling == NeighbourSampling::Stratified && keep > 0;
  NeighbourGraph g;
  g.offset.assign(n + 1, 0);
  for (size_t i = 0; i < n; ++i) {
    auto& l = lists[i];
    const bool cap = keep > 0 && l.size() > keep;
    if (keep > 0 && o.neighbour_sampling == NeighbourSampling::Strongest) {
      if (cap) {
        std::partial_sort(l.begin(), l.begin() + keep, l.end(), [](const auto& a, const auto& b) {
          return a.first != b.first ? a.first > b.first : a.second < b.second;
        });
        l.resize(keep);
      }
      std::sort(l.begin(), l.end(),
                [](const auto& a, const auto& b) { return a.second < b.second; });
    }
    if (cap && stratified) {  // only without a radius: lists of every other point
      const double stride = static_cast<double>(l.size()) / keep;
      std::vector<std::pair<float, uint32_t>> kept;
      for (size_t t = 0; t < keep; ++t) {
        auto e = l[static_cast<size_t>((t + 0.5) * stride)];
        e.first = static_cast<float>(e.first * stride);  // each stands for `stride` candidates
        kept.push_back(e);
      }
      l.swap(kept);
    }
    g.offset[i + 1] = g.offset[i] + static_cast<uint32_t>(l.size());
  }
  g.index.resize(g.offset[n]);
  g.weight.resize(g.offset[n]);
  for (size_t i = 0; i < n; ++i)
    for (size_t e = 0; e < lists[i].size(); ++e) {
      g.index[g.offset[i] + e] = lists[i][e].second;
      g.weight[g.offset[i] + e] = lists[i][e].first;
    }
  normaliseGraph(g, o.normalisation);
  return g;
}

void normaliseGraph(NeighbourGraph& g, Normalisation normalisation) {
  const size_t n = g.offset.size() - 1;
  g.row_scale.assign(n, 1.0f);
  if (normalisation == Normalisation::None || n == 0) return;
  std::vector<double> degree(n, 0.0);
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i)
      for (uint32_t e = g.offset[i]; e < g.offset[i + 1]; ++e) degree[i] += g.weight[e];
  });
  if (normalisation == Normalisation::Symmetric) {
    std::vector<double> inverse_root(n);
    for (size_t i = 0; i < n; ++i)
      inverse_root[i] = degree[i] > 0 ? 1.0 / std::sqrt(degree[i]) : 0.0;
    parallelFor(n, [&](size_t begin, size_t end) {
      for (size_t i = begin; i < end; ++i)
        for (uint32_t e = g.offset[i]; e < g.offset[i + 1]; ++e)
          g.weight[e] =
              static_cast<float>(g.weight[e] * inverse_root[i] * inverse_root[g.index[e]]);
    });
  } else if (normalisation == Normalisation::After) {
    for (size_t i = 0; i < n; ++i)
      g.row_scale[i] = degree[i] > 0 ? static_cast<float>(1.0 / degree[i]) : 0.0f;
  } else if (normalisation == Normalisation::Mean) {
    double sum = 0;
    for (double d : degree) sum += d;
    std::fill(g.row_scale.begin(), g.row_scale.end(),
              sum > 0 ? static_cast<float>(static_cast<double>(n) / sum) : 0.0f);
  }
}

std::vector<float> meanField(const CrfInput& in, const CrfOptions& o,
                             const NeighbourGraph& smoothness, const NeighbourGraph& semantic) {
  check(in);
  o.validate(in.classes);
  const size_t n = in.size();
  const int m = in.classes;
  std::vector<float> q = in.probability, next(q.size());
  std::vector<float> log_p(q.size());
  for (size_t i = 0; i < q.size(); ++i) log_p[i] = std::log(std::max(in.probability[i], 1e-30f));
  for (int it = 0; it < o.iterations; ++it) {
    parallelFor(n, [&](size_t begin, size_t end) {
      std::vector<double> f1(m), f2(m), energy(m);
      for (size_t i = begin; i < end; ++i) {
        std::fill(f1.begin(), f1.end(), 0.0);
        std::fill(f2.begin(), f2.end(), 0.0);
        double s1 = 0, s2 = 0;
        for (uint32_t e = smoothness.offset[i]; e < smoothness.offset[i + 1]; ++e) {
          const float w = smoothness.weight[e];
          const float* qj = &q[size_t{smoothness.index[e]} * m];
          for (int c = 0; c < m; ++c) f1[c] += w * qj[c];
          s1 += w;
        }
        for (uint32_t e = semantic.offset[i]; e < semantic.offset[i + 1]; ++e) {
          const float w = semantic.weight[e];
          const float* qj = &q[size_t{semantic.index[e]} * m];
          for (int c = 0; c < m; ++c) f2[c] += w * qj[c];
          s2 += w;
        }
        const double r1 = smoothness.row_scale[i], r2 = semantic.row_scale[i];
        double best = -1e300;
        for (int l = 0; l < m; ++l) {
          double pairwise2 = 0;
          if (o.compat.empty()) {
            pairwise2 = s2 - f2[l];  // Potts
          } else {
            for (int k = 0; k < m; ++k) pairwise2 += o.compat[l][k] * f2[k];
          }
          energy[l] = log_p[i * m + l] - o.w1 * r1 * (s1 - f1[l]) - o.w2 * r2 * pairwise2;
          best = std::max(best, energy[l]);
        }
        double sum = 0;
        for (int l = 0; l < m; ++l) sum += (energy[l] = std::exp(energy[l] - best));
        for (int l = 0; l < m; ++l) next[i * m + l] = static_cast<float>(energy[l] / sum);
      }
    });
    q.swap(next);
  }
  return q;
}

std::vector<float> meanField(const CrfInput& in, const CrfOptions& o) {
  return meanField(in, o, buildNeighbourGraph(in, o, 1), buildNeighbourGraph(in, o, 2));
}

std::vector<double> meanFieldBruteForce(const CrfInput& in, const CrfOptions& o) {
  check(in);
  o.validate(in.classes);
  const size_t n = in.size();
  const int m = in.classes;
  const KernelParams k1 = paramsOf(o, 1), k2 = paramsOf(o, 2);
  // Kernel matrices in full, normalised as asked.
  std::vector<double> a(n * n, 0.0), b(n * n, 0.0), d1(n, 0.0), d2(n, 0.0);
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      a[i * n + j] = kernelValue(in, k1, i, j);
      b[i * n + j] = kernelValue(in, k2, i, j);
      d1[i] += a[i * n + j];
      d2[i] += b[i * n + j];
    }
  double mean1 = 0, mean2 = 0;
  for (size_t i = 0; i < n; ++i) mean1 += d1[i] / n, mean2 += d2[i] / n;
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j) {
      if (o.normalisation == Normalisation::Mean) {
        a[i * n + j] /= mean1;
        b[i * n + j] /= mean2;
      } else if (o.normalisation == Normalisation::Symmetric) {
        a[i * n + j] /= std::sqrt(d1[i] * d1[j]);
        b[i * n + j] /= std::sqrt(d2[i] * d2[j]);
      } else if (o.normalisation == Normalisation::After) {
        a[i * n + j] /= d1[i];
        b[i * n + j] /= d2[i];
      }
    }
  std::vector<double> q(in.probability.begin(), in.probability.end()), next(q.size());
  for (int it = 0; it < o.iterations; ++it) {
    parallelFor(n, [&](size_t begin, size_t end) {
      std::vector<double> energy(m);
      for (size_t i = begin; i < end; ++i) {
        double best = -1e300;
        for (int l = 0; l < m; ++l) {
          double e1 = 0, e2 = 0;
          for (size_t j = 0; j < n; ++j) {
            if (j == i) continue;
            e1 += a[i * n + j] * (1.0 - q[j * m + l]);
            double mu_q = 0;
            for (int k = 0; k < m; ++k)
              mu_q += (o.compat.empty() ? (k == l ? 0.0 : 1.0) : o.compat[l][k]) * q[j * m + k];
            e2 += b[i * n + j] * mu_q;
          }
          energy[l] =
              std::log(std::max<double>(in.probability[i * m + l], 1e-30)) - o.w1 * e1 - o.w2 * e2;
          best = std::max(best, energy[l]);
        }
        double sum = 0;
        for (int l = 0; l < m; ++l) sum += (energy[l] = std::exp(energy[l] - best));
        for (int l = 0; l < m; ++l) next[i * m + l] = energy[l] / sum;
      }
    });
    q.swap(next);
  }
  return q;
}

}  // namespace semap::gpu::crf

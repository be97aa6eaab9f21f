// The CRF's candidate search and sampling, against brute force: every point within the
// radius is a candidate, candidates are few beyond it, and the sampled graph's row sums
// estimate the full ones without bias.
#include <gtest/gtest.h>

#include <iostream>
#include <random>
#include <set>
#include <tuple>

#include "gpu/crf/cell_grid.h"
#include "gpu/crf/crf_reference.h"

namespace semap::gpu::crf {
namespace {

std::vector<Eigen::Vector3f> randomCloud(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<Eigen::Vector3f> p(n);
  for (auto& x : p) x = Eigen::Vector3f(u(rng), u(rng), 0.3f * u(rng));
  return p;
}

TEST(CrfCellGrid, CandidatesHoldEveryPointWithinTheRadius) {
  const std::vector<Eigen::Vector3f> p = randomCloud(3000, 1);
  const float radius = 0.2f;
  const CellGrid grid = buildCellGrid(p, radius);
  size_t within = 0, candidates = 0;
  for (size_t i = 0; i < p.size(); i += 7) {
    const CandidateRanges r = candidateRanges(grid, p[i], i);
    std::set<uint32_t> found;
    uint32_t total = 0;
    for (int k = 0; k < r.count; ++k) {
      ASSERT_LT(r.begin[k], r.end[k]);
      if (k > 0) {
        ASSERT_LE(r.end[k - 1], r.begin[k]);  // disjoint, in order
      }
      for (uint32_t e = r.begin[k]; e < r.end[k]; ++e) found.insert(grid.order[e]);
      total += r.end[k] - r.begin[k];
    }
    ASSERT_EQ(total, r.total);
    ASSERT_EQ(found.size(), total);
    ASSERT_TRUE(found.count(static_cast<uint32_t>(i)));  // the point itself
    for (size_t j = 0; j < p.size(); ++j)
      if ((p[j] - p[i]).squaredNorm() <= radius * radius) {
        ASSERT_TRUE(found.count(static_cast<uint32_t>(j))) << i << " misses " << j;
        ++within;
      }
    candidates += total;
  }
  // The search hugs the sphere: in a volume, at least a third of the candidates lie
  // within the radius (a 3 x 3 x 3 block of radius-sized cells would give 4/27 = 15 %).
  EXPECT_GT(double(within) / candidates, 0.33);
}

// Dense clouds are sorted by counting over the occupied box of cells, sparse ones (two
// clusters far apart) by a comparison sort: both in (cell x, y, z, index) order.
TEST(CrfCellGrid, OrderIsByCellThenIndex) {
  std::vector<Eigen::Vector3f> sparse = randomCloud(2000, 4);
  for (size_t i = 0; i < sparse.size(); i += 2) sparse[i] += Eigen::Vector3f(500, -300, 80);
  for (const auto& cloud : {randomCloud(5000, 3), sparse}) {
    const CellGrid grid = buildCellGrid(cloud, 0.2);
    ASSERT_EQ(grid.order.size(), cloud.size());
    for (size_t e = 1; e < grid.order.size(); ++e) {
      const uint32_t a = grid.order[e - 1], b = grid.order[e];
      const auto ca = grid.cell_of[a], cb = grid.cell_of[b];
      const auto ka = std::make_tuple(ca.x(), ca.y(), ca.z(), a);
      const auto kb = std::make_tuple(cb.x(), cb.y(), cb.z(), b);
      ASSERT_LT(ka, kb) << "at " << e;
      ASSERT_EQ(grid.cell_index[b] - grid.cell_index[a], (ca == cb).all() ? 0u : 1u);
    }
  }
}

TEST(CrfCellGrid, SamplesSpreadEvenlyAndStayInRange) {
  for (uint32_t total : {33u, 64u, 1000u, 123457u, 4000000000u})
    for (uint32_t samples : {1u, 32u, 1024u}) {
      if (total <= samples) continue;
      uint32_t previous = 0;
      for (uint32_t t = 0; t < samples; ++t) {
        const uint32_t s = sampleIndex(t, total, samples);
        const double exact = std::floor((t + 0.5) * double(total) / samples);
        ASSERT_EQ(s, static_cast<uint32_t>(exact)) << total << " " << samples << " " << t;
        ASSERT_LT(s, total);
        if (t > 0) {
          ASSERT_GT(s, previous);
        }
        previous = s;
      }
    }
}

TEST(CrfCellGrid, TheWalkVisitsTheSampledPositionsOfEveryRange) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    // Ranges with gaps between them, some of a single candidate.
    CandidateRanges r;
    r.count = 1 + static_cast<int>(rng() % kMaxCandidateRanges);
    uint32_t at = rng() % 50;
    for (int k = 0; k < r.count; ++k) {
      r.begin[k] = at;
      r.end[k] = at + 1 + (k % 3 == 0 ? 0 : rng() % 400);
      r.total += r.end[k] - r.begin[k];
      at = r.end[k] + rng() % 30;
    }
    std::vector<uint32_t> positions;  // every candidate's position in `order`
    for (int k = 0; k < r.count; ++k)
      for (uint32_t e = r.begin[k]; e < r.end[k]; ++e) positions.push_back(e);
    for (uint32_t samples : {1u, 7u, 32u, r.total}) {
      if (samples > r.total) continue;
      std::vector<uint32_t> visited;
      forEachSampledCandidate(r, samples, [&](uint32_t e) { visited.push_back(e); });
      ASSERT_EQ(visited.size(), samples);
      for (uint32_t t = 0; t < samples; ++t)
        ASSERT_EQ(visited[t], positions[sampleIndex(t, r.total, samples)])
            << "trial " << trial << ", " << samples << " of " << r.total << ", sample " << t;
    }
  }
}

TEST(CrfCellGrid, SampledRowSumsEstimateTheFullOnes) {
  CrfInput in;
  in.classes = 2;
  in.position = randomCloud(20000, 2);
  for (size_t i = 0; i < in.size(); ++i) {
    in.normal.emplace_back(0, 0, 1);
    in.probability.push_back(0.5f), in.probability.push_back(0.5f);
  }
  CrfOptions o;
  o.theta_pn = 0.05, o.theta_ps = 0.05, o.radius_sigmas = 3, o.normalisation = Normalisation::None;
  o.max_neighbours = 0;
  const NeighbourGraph full = buildNeighbourGraph(in, o, 1);
  o.max_neighbours = 32;
  const NeighbourGraph sampled = buildNeighbourGraph(in, o, 1);
  double full_sum = 0, sampled_sum = 0, row_error = 0;
  for (size_t i = 0; i < in.size(); ++i) {
    double a = 0, b = 0;
    for (uint32_t e = full.offset[i]; e < full.offset[i + 1]; ++e) a += full.weight[e];
    for (uint32_t e = sampled.offset[i]; e < sampled.offset[i + 1]; ++e) b += sampled.weight[e];
    ASSERT_LE(sampled.offset[i + 1] - sampled.offset[i], 32u);
    full_sum += a, sampled_sum += b;
    row_error += std::abs(b - a) / a;
  }
  EXPECT_LT(sampled.index.size(), full.index.size() / 4);  // it did sample
  EXPECT_NEAR(sampled_sum / full_sum, 1.0, 0.02);          // no bias overall
  std::cout << "sampled / full row sums: " << sampled_sum / full_sum << ", mean relative row error "
            << row_error / in.size() << "\n";
  // Rows stay close, not just their total (measured 0.21 at K = 32 in this volume).
  EXPECT_LT(row_error / in.size(), 0.3);
}

}  // namespace
}  // namespace semap::gpu::crf

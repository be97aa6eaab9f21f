// The CRF's C++ reference: without truncation it is the exact mean-field (brute force, in
// double) for every normalisation; truncation and the neighbour cap behave as documented;
// the options' JSON is strict.
#include "gpu/crf/crf_reference.h"

#include <gtest/gtest.h>

#include <iostream>
#include <nlohmann/json.hpp>
#include <random>

#include "gpu/crf/crf_gpu.h"
#include "gpu/crf/crf_graph_gpu.h"
#include "gpu/crf/dense_crf.h"
#include "support/crf_graphs.h"
#include "support/gpu_fixture.h"
#include "synth/noisy_cloud.h"

namespace semap::gpu::crf {
namespace {

// Two noisy planes with two classes each mostly right, normals per plane.
CrfInput twoPlanes(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  CrfInput in;
  in.classes = 3;
  for (size_t i = 0; i < n; ++i) {
    const bool floor = i % 2 == 0;
    in.position.push_back(floor ? Eigen::Vector3f(u(rng), u(rng), 0)
                                : Eigen::Vector3f(u(rng), 0, u(rng)));
    in.normal.push_back(floor ? Eigen::Vector3f(0, 0, 1) : Eigen::Vector3f(0, 1, 0));
    float p[3] = {0.2f * u(rng), 0.2f * u(rng), 0.2f * u(rng)};
    p[floor ? 0 : 1] += u(rng) < 0.7f ? 0.8f : 0.0f;
    const float sum = p[0] + p[1] + p[2] + 1e-3f;
    for (float v : p) in.probability.push_back((v + 1e-3f / 3) / sum);
  }
  return in;
}

class ExactWithoutTruncation : public ::testing::TestWithParam<Normalisation> {};

TEST_P(ExactWithoutTruncation, MatchesBruteForce) {
  const CrfInput in = twoPlanes(400, 3);
  CrfOptions o;
  o.theta_pn = 0.1, o.theta_ps = 0.3, o.radius_sigmas = 0, o.max_neighbours = 0;
  o.normalisation = GetParam();
  if (GetParam() == Normalisation::None) o.w1 = 0.05, o.w2 = 0.05;  // sums over 400 points
  o.compat = {{0, 1, 2}, {1, 0, 1}, {2, 1, 0}};
  const std::vector<float> q = meanField(in, o);
  const std::vector<double> exact = meanFieldBruteForce(in, o);
  double worst = 0;
  for (size_t i = 0; i < q.size(); ++i) worst = std::max(worst, std::abs(q[i] - exact[i]));
  EXPECT_LT(worst, 1e-4);
  for (size_t i = 0; i < in.size(); ++i)
    EXPECT_NEAR(q[3 * i] + q[3 * i + 1] + q[3 * i + 2], 1.f, 1e-5);
}

INSTANTIATE_TEST_SUITE_P(Normalisations, ExactWithoutTruncation,
                         ::testing::Values(Normalisation::None, Normalisation::Symmetric,
                                           Normalisation::After, Normalisation::Mean));

TEST(CrfReference, TruncatedKernelStaysCloseAndSmooths) {
  const CrfInput in = twoPlanes(1500, 4);
  CrfOptions o;
  o.theta_pn = 0.05, o.theta_ps = 0.15, o.radius_sigmas = 3, o.max_neighbours = 0;
  o.normalisation = Normalisation::After;
  const std::vector<float> truncated = meanField(in, o);
  CrfOptions full = o;
  full.radius_sigmas = 0;
  const std::vector<double> exact = meanFieldBruteForce(in, full);
  double l1 = 0;
  for (size_t i = 0; i < truncated.size(); ++i) l1 += std::abs(truncated[i] - exact[i]);
  EXPECT_LT(l1 / in.size(), 1e-2);  // mean L1 per point, 3 sigmas keep 98.9 % of the mass
  // Smoothing: the share of points labelled as their plane grows.
  auto right = [&](const std::vector<float>& q) {
    size_t ok = 0;
    for (size_t i = 0; i < in.size(); ++i) {
      const size_t want = i % 2 == 0 ? 0 : 1;
      ok += q[3 * i + want] >= q[3 * i + (want ^ 1)] && q[3 * i + want] >= q[3 * i + 2];
    }
    return double(ok) / in.size();
  };
  EXPECT_GT(right(truncated), right(in.probability) + 0.1);
}

TEST(CrfReference, NeighbourCapKeepsTheStrongest) {
  const CrfInput in = twoPlanes(300, 5);
  CrfOptions o;
  o.theta_pn = 0.2, o.theta_ps = 0.2, o.radius_sigmas = 0, o.max_neighbours = 8;
  o.neighbour_sampling = NeighbourSampling::Strongest;
  o.normalisation = Normalisation::None;  // the kernel values themselves, to compare
  const NeighbourGraph capped = buildNeighbourGraph(in, o, 1);
  o.max_neighbours = 0;
  const NeighbourGraph all = buildNeighbourGraph(in, o, 1);
  ASSERT_EQ(capped.offset.back(), 300u * 8);
  ASSERT_EQ(all.offset.back(), 300u * 299);
  for (size_t i = 0; i < 300; i += 37) {
    std::vector<float> weights(all.weight.begin() + all.offset[i],
                               all.weight.begin() + all.offset[i + 1]);
    std::sort(weights.rbegin(), weights.rend());
    float weakest_kept = 1e30f;
    for (uint32_t e = capped.offset[i]; e < capped.offset[i + 1]; ++e) {
      weakest_kept = std::min(weakest_kept, capped.weight[e]);
      EXPECT_NE(capped.index[e], i);  // j != i
      if (e > capped.offset[i]) {
        EXPECT_LT(capped.index[e - 1], capped.index[e]);  // ascending
      }
    }
    EXPECT_EQ(weakest_kept, weights[7]);
  }
}

class CrfGpuTest : public test::GpuTest, public ::testing::WithParamInterface<Normalisation> {};

TEST_P(CrfGpuTest, IterationsMatchTheReference) {
  const CrfInput in = twoPlanes(3000, 6);
  CrfOptions o;
  o.theta_pn = 0.05, o.theta_ps = 0.15, o.radius_sigmas = 3, o.max_neighbours = 32;
  o.normalisation = GetParam();
  if (GetParam() == Normalisation::Symmetric) o.compat = {{0, 1, 2}, {1, 0, 1}, {2, 1, 0}};
  const NeighbourGraph g1 = buildNeighbourGraph(in, o, 1), g2 = buildNeighbourGraph(in, o, 2);
  const std::vector<float> reference = meanField(in, o, g1, g2);
  CrfTimings timings;
  const std::vector<float> gpu = CrfGpu(context(), in.classes, o).run(in, g1, g2, &timings);
  ASSERT_EQ(gpu.size(), reference.size());
  double worst = 0;
  for (size_t i = 0; i < gpu.size(); ++i)
    worst = std::max(worst, double(std::abs(gpu[i] - reference[i])));
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(timings.iterations_ms, 0.0);
}

class CrfGpuExactTest : public test::GpuTest {};

TEST_F(CrfGpuExactTest, GraphOnTheGpuEqualsTheReference) {
  const synth::NoisyCloud cloud = synth::noisyRoomCloud(20'000, 0.65, 3);
  const CrfInput in{static_cast<int>(cloud.classes.size()), cloud.position, cloud.normal,
                    cloud.probability};
  CrfGraphBuilderGpu builder(context());
  // The cell grid built where the device wants it and on the device itself (a CPU device
  // has the host build it).
  CrfGraphBuilderGpu device_grid_builder(context(), 0, GridBuild::Device);
  for (int keep : {16, 0})
    for (Normalisation normalisation :
         {Normalisation::After, Normalisation::Symmetric, Normalisation::Mean}) {
      CrfOptions o;
      o.max_neighbours = keep;
      o.normalisation = normalisation;
      o = o.resolved(cloud.median_depth *
                     (keep == 0 ? 0.3 : 1.0));  // all neighbours: a smaller radius
      for (int kernel : {1, 2}) {
        SCOPED_TRACE("keep " + std::to_string(keep) + " kernel " + std::to_string(kernel));
        const NeighbourGraph cpu = buildNeighbourGraph(in, o, kernel);
        double gpu_ms = 0;
        const NeighbourGraph gpu = builder.build(in, o, kernel, &gpu_ms).download();
        test::expectSameGraph(gpu, cpu);
        EXPECT_GT(gpu_ms, 0.0);
        test::expectSameGraph(device_grid_builder.build(in, o, kernel).download(), cpu);
      }
    }
  // "Strongest": the same rows, but for near-ties at the K-th place (GPU and C++ exp round
  // differently), and Q the same.
  CrfOptions o;
  o.max_neighbours = 16;
  o.neighbour_sampling = NeighbourSampling::Strongest;
  o = o.resolved(cloud.median_depth * 0.5);
  for (int kernel : {1, 2}) {
    const NeighbourGraph cpu = buildNeighbourGraph(in, o, kernel);
    const NeighbourGraph gpu = builder.build(in, o, kernel).download();
    ASSERT_EQ(gpu.offset, cpu.offset);
    size_t differing = 0;
    for (size_t i = 0; i + 1 < cpu.offset.size(); ++i)
      differing +=
          !std::equal(cpu.index.begin() + cpu.offset[i], cpu.index.begin() + cpu.offset[i + 1],
                      gpu.index.begin() + gpu.offset[i]);
    EXPECT_LE(differing, in.size() / 1000) << "kernel " << kernel;
  }
  // The iterations over the GPU's graphs equal the reference's over the same graphs.
  const DeviceGraph g1 = builder.build(in, o, 1), g2 = builder.build(in, o, 2);
  const std::vector<float> q = CrfGpu(context(), in.classes, o).run(in, g1, g2);
  const std::vector<float> reference = meanField(in, o, g1.download(), g2.download());
  double worst = 0;
  for (size_t i = 0; i < q.size(); ++i)
    worst = std::max(worst, double(std::abs(q[i] - reference[i])));
  EXPECT_LT(worst, 1e-4);
}

TEST_F(CrfGpuExactTest, CleansANoisyRoomCloud) {
  // 35 % of the points wrong in spatially correlated blobs: "after" with strong weights
  // fixes most, the (map-tuned) defaults many (92.99 %; the earlier defaults, mean
  // normalisation within three bandwidths and w1 = 2, 90.0 %).
  const synth::NoisyCloud cloud = synth::noisyRoomCloud(40'000, 0.65, 2);
  const CrfInput in{static_cast<int>(cloud.classes.size()), cloud.position, cloud.normal,
                    cloud.probability};
  CrfOptions strong;
  strong.normalisation = Normalisation::After, strong.w1 = 5, strong.w2 = 5;
  const CrfOptions o = strong.resolved(cloud.median_depth);
  const std::vector<float> q =
      CrfGpu(context(), in.classes, o)
          .run(in, buildNeighbourGraph(in, o, 1), buildNeighbourGraph(in, o, 2));
  const std::vector<float> q_defaults =
      DenseCrf(context(), in.classes, CrfOptions{}.resolved(cloud.median_depth)).run(in);
  auto accuracy = [&](const std::vector<float>& p) {
    size_t right = 0;
    for (size_t i = 0; i < cloud.truth.size(); ++i) {
      const float* row = &p[i * in.classes];
      right += std::max_element(row, row + in.classes) - row == cloud.truth[i];
    }
    return double(right) / cloud.truth.size();
  };
  const double before = accuracy(cloud.probability), after = accuracy(q),
               defaults = accuracy(q_defaults);
  std::cout << "noisy room cloud: " << before << " -> " << after << " (after, w = 5), " << defaults
            << " (defaults)\n";
  EXPECT_LT(before, 0.70);
  EXPECT_GE(after, 0.95);
  EXPECT_GE(defaults, 0.92);
}

TEST_F(CrfGpuExactTest, WithoutTruncationMatchesBruteForce) {
  const CrfInput in = twoPlanes(3000, 7);
  CrfOptions o;
  o.theta_pn = 0.05, o.theta_ps = 0.15, o.radius_sigmas = 0, o.max_neighbours = 0;
  o.w1 = 0.01, o.w2 = 0.01;  // each point sums over 2999 others
  const std::vector<float> gpu =
      CrfGpu(context(), in.classes, o)
          .run(in, buildNeighbourGraph(in, o, 1), buildNeighbourGraph(in, o, 2));
  const std::vector<double> exact = meanFieldBruteForce(in, o);
  double worst = 0;
  for (size_t i = 0; i < gpu.size(); ++i) worst = std::max(worst, std::abs(gpu[i] - exact[i]));
  EXPECT_LT(worst, 1e-4);
}

TEST_F(CrfGpuExactTest, DenseCrfReordersAndRestoresThePoints) {
  // All neighbours within the radius: the spatial order changes nothing but the order of
  // summation, so DenseCrf's Q, back in the input's order, equals the reference's.
  const CrfInput in = twoPlanes(4000, 8);
  CrfOptions o;
  o.theta_pn = 0.05, o.theta_ps = 0.1, o.radius_sigmas = 3, o.max_neighbours = 0;
  DenseCrfReport report;
  const std::vector<float> q = DenseCrf(context(), in.classes, o).run(in, &report);
  const std::vector<float> reference = meanField(in, o);
  ASSERT_EQ(q.size(), reference.size());
  double worst = 0;
  for (size_t i = 0; i < q.size(); ++i)
    worst = std::max(worst, double(std::abs(q[i] - reference[i])));
  EXPECT_LT(worst, 1e-4);
  EXPECT_TRUE(report.graph_on_gpu);
  EXPECT_GT(report.edges[0], 0u);
  // The order itself: a permutation.
  std::vector<uint32_t> order = mortonOrder(in.position, 0.05);
  std::sort(order.begin(), order.end());
  for (size_t k = 0; k < order.size(); ++k) ASSERT_EQ(order[k], k);
}

TEST_F(CrfGpuExactTest, SlicedGraphsGiveTheSameResult) {
  // Edge arrays limited to 64 KiB: 512 points per slice at K = 32, so 3000 points make six
  // slices. The graph, downloaded, is the reference's; Q equals the one-slice run.
  const CrfInput in = twoPlanes(3000, 9);
  for (Normalisation normalisation : {Normalisation::Symmetric, Normalisation::After}) {
    CrfOptions o;
    o.theta_pn = 0.05, o.theta_ps = 0.1, o.radius_sigmas = 3, o.max_neighbours = 32;
    o.normalisation = normalisation;
    constexpr uint64_t kLimit = 64 * 1024;
    EXPECT_EQ(slicePoints(in.size(), o.max_neighbours, kLimit), 512u);
    CrfGraphBuilderGpu sliced_builder(context(), kLimit);
    const DeviceGraph sliced = sliced_builder.build(in, o, 2);
    EXPECT_EQ(sliced.slices.size(), 6u);
    const NeighbourGraph reference = buildNeighbourGraph(in, o, 2);
    const NeighbourGraph downloaded = sliced.download();
    EXPECT_EQ(downloaded.offset, reference.offset);
    EXPECT_EQ(downloaded.index, reference.index);
    const std::vector<float> whole = DenseCrf(context(), in.classes, o).run(in);
    const std::vector<float> parts = DenseCrf(context(), in.classes, o, kLimit).run(in);
    double worst = 0;
    for (size_t i = 0; i < whole.size(); ++i)
      worst = std::max(worst, double(std::abs(whole[i] - parts[i])));
    EXPECT_LT(worst, 1e-6);
    // Host graphs ("strongest") are sliced on upload the same way.
    o.neighbour_sampling = NeighbourSampling::Strongest;
    const std::vector<float> strongest = DenseCrf(context(), in.classes, o).run(in);
    const std::vector<float> strongest_parts = DenseCrf(context(), in.classes, o, kLimit).run(in);
    worst = 0;
    for (size_t i = 0; i < whole.size(); ++i)
      worst = std::max(worst, double(std::abs(strongest[i] - strongest_parts[i])));
    EXPECT_LT(worst, 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(Normalisations, CrfGpuTest,
                         ::testing::Values(Normalisation::None, Normalisation::Symmetric,
                                           Normalisation::After, Normalisation::Mean));

TEST(CrfOptions, JsonIsStrict) {
  CrfOptions o = CrfOptions::fromJson({{"iterations", 3},
                                       {"normalisation", "symmetric"},
                                       {"compat", {{0, 1}, {1, 0}}},
                                       {"neighbour_sampling", "strongest"}});
  EXPECT_EQ(o.neighbour_sampling, NeighbourSampling::Strongest);
  EXPECT_THROW(CrfOptions::fromJson({{"neighbour_sampling", "random"}}), std::invalid_argument);
  EXPECT_EQ(o.iterations, 3);
  EXPECT_EQ(o.normalisation, Normalisation::Symmetric);
  EXPECT_NO_THROW(o.validate(2));
  EXPECT_THROW(o.validate(3), std::invalid_argument);  // compat is 2 x 2
  EXPECT_THROW(CrfOptions::fromJson({{"iteratons", 3}}), std::invalid_argument);
  EXPECT_THROW(CrfOptions::fromJson({{"normalisation", "sideways"}}), std::invalid_argument);
  EXPECT_THROW(CrfOptions::fromJson({{"w1", "heavy"}}), std::invalid_argument);
  CrfOptions asym;
  asym.compat = {{0, 1}, {2, 0}};
  EXPECT_THROW(asym.validate(2), std::invalid_argument);
  // Fuzzing (fuzz/regressions/crf_options/): a short last row was read past its end while
  // checking symmetry; an iteration count beyond int's range was converted undefinedly.
  CrfOptions jagged;
  jagged.compat = {{2, 1, 2}, {1, 0, 1}, {2}};
  EXPECT_THROW(jagged.validate(3), std::invalid_argument);
  EXPECT_THROW(CrfOptions::fromJson({{"iterations", 1e40}}), std::invalid_argument);
  EXPECT_THROW(CrfOptions::fromJson({{"max_neighbours", 2.5}}), std::invalid_argument);
  const CrfOptions resolved = CrfOptions{}.resolved(3.0);
  EXPECT_NEAR(resolved.theta_pn, 0.21, 1e-12);
  EXPECT_EQ(CrfOptions::fromJson(resolved.toJson()).theta_ps, resolved.theta_ps);
}

}  // namespace
}  // namespace semap::gpu::crf

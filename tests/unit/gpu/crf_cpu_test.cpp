// The CRF's fast CPU path against the reference it implements: the same graphs (rows,
// order, weights within float rounding) for every normalisation and cap, the same Q over the
// same graphs for every class count's padding and with a compatibility matrix, and the whole
// DenseCrf on the CPU equal to the one on the Vulkan device.
#include "gpu/crf/crf_cpu.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "gpu/crf/dense_crf.h"
#include "support/crf_graphs.h"
#include "support/gpu_fixture.h"
#include "synth/noisy_cloud.h"

namespace semap::gpu::crf {
namespace {

CrfInput inputOf(const synth::NoisyCloud& cloud) {
  return {static_cast<int>(cloud.classes.size()), cloud.position, cloud.normal, cloud.probability};
}

// A cloud of `classes` classes (rows summing to 1) on two planes, normals per plane.
CrfInput planes(size_t n, int classes, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  CrfInput in;
  in.classes = classes;
  for (size_t i = 0; i < n; ++i) {
    const bool floor = i % 2 == 0;
    in.position.push_back(floor ? Eigen::Vector3f(u(rng), u(rng), 0)
                                : Eigen::Vector3f(u(rng), 0, u(rng)));
    in.normal.push_back(floor ? Eigen::Vector3f(0, 0, 1) : Eigen::Vector3f(0, 1, 0));
    std::vector<float> p(classes);
    for (float& v : p) v = 0.05f + u(rng);
    p[floor ? 0 : classes - 1] += 2.0f;
    float sum = 0;
    for (float v : p) sum += v;
    for (float v : p) in.probability.push_back(v / sum);
  }
  return in;
}

double worstDifference(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    worst = std::max(worst, double(std::abs(a[i] - b[i])));
  return worst;
}

TEST(CrfCpu, GraphsEqualTheReference) {
  const synth::NoisyCloud cloud = synth::noisyRoomCloud(20'000, 0.65, 3);
  const CrfInput in = inputOf(cloud);
  for (int keep : {16, 0})
    for (Normalisation normalisation : {Normalisation::None, Normalisation::After,
                                        Normalisation::Symmetric, Normalisation::Mean}) {
      CrfOptions o;
      o.max_neighbours = keep;
      o.normalisation = normalisation;
      o = o.resolved(cloud.median_depth * (keep == 0 ? 0.3 : 1.0));  // uncapped: smaller radius
      for (int kernel : {1, 2}) {
        SCOPED_TRACE("keep " + std::to_string(keep) + " kernel " + std::to_string(kernel) +
                     " normalisation " + std::to_string(static_cast<int>(normalisation)));
        test::expectSameGraph(buildGraphCpu(in, o, kernel), buildNeighbourGraph(in, o, kernel));
      }
    }
}

TEST(CrfCpu, IterationsMatchTheReferenceForEveryPadding) {
  // 3 classes pad to 8, 8 to 8, 9 and 14 to 16, 33 to 40: every row layout the switch has.
  for (int classes : {3, 8, 9, 14, 33})
    for (bool potts : {true, false}) {
      SCOPED_TRACE("classes " + std::to_string(classes) + (potts ? " Potts" : " compat"));
      const CrfInput in = planes(3000, classes, 5 + classes);
      CrfOptions o;
      o.theta_pn = 0.05, o.theta_ps = 0.15, o.radius_sigmas = 3, o.max_neighbours = 32;
      if (!potts) {
        o.compat.assign(classes, std::vector<double>(classes));
        for (int l = 0; l < classes; ++l)
          for (int k = 0; k < classes; ++k) o.compat[l][k] = std::abs(l - k) * 0.5;
      }
      const NeighbourGraph g1 = buildNeighbourGraph(in, o, 1), g2 = buildNeighbourGraph(in, o, 2);
      EXPECT_LT(worstDifference(meanFieldCpu(in, o, g1, g2), meanField(in, o, g1, g2)), 1e-4);
    }
}

TEST(CrfCpu, TheStrongestAndTheUntruncatedKernelsTakeTheReferenceBuilder) {
  const CrfInput in = planes(1500, 3, 2);
  CrfOptions o;
  o.theta_pn = 0.05, o.theta_ps = 0.15, o.radius_sigmas = 3, o.max_neighbours = 8;
  o.neighbour_sampling = NeighbourSampling::Strongest;
  EXPECT_EQ(buildGraphCpu(in, o, 2).index, buildNeighbourGraph(in, o, 2).index);
  o.radius_sigmas = 0, o.max_neighbours = 0;
  EXPECT_EQ(buildGraphCpu(in, o, 1).index, buildNeighbourGraph(in, o, 1).index);
}

TEST(CrfCpu, RejectsInconsistentInput) {
  CrfInput in = planes(100, 3, 1);
  CrfOptions o;
  o.theta_pn = 0.05, o.theta_ps = 0.15;
  in.probability.pop_back();
  EXPECT_THROW(buildGraphCpu(in, o, 1), std::invalid_argument);
  const NeighbourGraph empty{{0}, {}, {}, {}};
  EXPECT_THROW(meanFieldCpu(planes(100, 3, 1), o, empty, empty), std::invalid_argument);
}

class CrfCpuAgainstDevice : public test::GpuTest {};

TEST_F(CrfCpuAgainstDevice, DenseCrfOnTheCpuEqualsTheOneOnTheDevice) {
  // The default options (capped stratified graphs, symmetric normalisation) on a noisy room:
  // both paths order the points alike and keep the same neighbours, so Q agrees to rounding.
  const synth::NoisyCloud cloud = synth::noisyRoomCloud(30'000, 0.65, 4);
  const CrfInput in = inputOf(cloud);
  const CrfOptions o = CrfOptions{}.resolved(cloud.median_depth);
  DenseCrfReport cpu_report, device_report;
  const std::vector<float> cpu = DenseCrf(o).run(in, &cpu_report);
  const std::vector<float> device = DenseCrf(context(), in.classes, o).run(in, &device_report);
  EXPECT_LT(worstDifference(cpu, device), 1e-4);
  EXPECT_TRUE(cpu_report.on_cpu);
  EXPECT_FALSE(device_report.on_cpu);
  EXPECT_EQ(cpu_report.edges[0], device_report.edges[0]);
  EXPECT_EQ(cpu_report.edges[1], device_report.edges[1]);
  // And it cleans the cloud as the device does.
  auto accuracy = [&](const std::vector<float>& q) {
    size_t right = 0;
    for (size_t i = 0; i < cloud.truth.size(); ++i) {
      const float* row = &q[i * in.classes];
      right += std::max_element(row, row + in.classes) - row == cloud.truth[i];
    }
    return double(right) / cloud.truth.size();
  };
  EXPECT_GT(accuracy(cpu), accuracy(cloud.probability) + 0.2);
}

}  // namespace
}  // namespace semap::gpu::crf

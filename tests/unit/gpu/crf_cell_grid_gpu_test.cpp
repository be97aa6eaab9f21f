// The cell grid built on the device against buildCellGrid, word for word: every point's cell
// and cell index, the order, the occupied cells and the neighbour table, on sparse and dense
// clouds, negative coordinates and points on cell faces; and the same errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "gpu/crf/cell_grid.h"
#include "gpu/crf/cell_grid_gpu.h"
#include "support/gpu_fixture.h"

namespace semap::gpu::crf {
namespace {

class CellGridGpuTest : public test::GpuTest {
 protected:
  DeviceCellGrid buildOnDevice(const std::vector<Eigen::Vector3f>& cloud, double radius) {
    std::vector<Eigen::Vector4f> padded(std::max<size_t>(cloud.size(), 1), Eigen::Vector4f::Zero());
    for (size_t i = 0; i < cloud.size(); ++i) padded[i] << cloud[i], 1.0f;
    const Buffer positions = uploadBuffer(context(), padded, "test.positions");
    CellGridBuilderGpu builder(context(), GridBuild::Device);
    return builder.build(positions, static_cast<uint32_t>(cloud.size()), radius);
  }

  void expectSameGrid(const std::vector<Eigen::Vector3f>& cloud, double radius) {
    const CellGrid host = buildCellGrid(cloud, radius);
    const DeviceCellGrid device = buildOnDevice(cloud, radius);
    const size_t n = cloud.size();
    ASSERT_EQ(device.cells, host.cells());
    EXPECT_EQ(device.cell, host.cell);
    std::vector<Eigen::Vector4i> cell_of(n);
    std::vector<uint32_t> order(n), first_cell(host.first_cell.size());
    std::vector<GridCell> occupied(host.occupied.size());
    device.cell_of.downloadSpan(std::span<Eigen::Vector4i>(cell_of));
    device.order.downloadSpan(std::span<uint32_t>(order));
    device.occupied.downloadSpan(std::span<GridCell>(occupied));
    device.first_cell.downloadSpan(std::span<uint32_t>(first_cell));
    for (size_t i = 0; i < n; ++i) {
      ASSERT_EQ(cell_of[i].head<3>(), host.cell_of[i].matrix()) << "point " << i;
      ASSERT_EQ(static_cast<uint32_t>(cell_of[i].w()), host.cell_index[i]) << "point " << i;
    }
    EXPECT_EQ(order, host.order);
    for (size_t k = 0; k < occupied.size(); ++k) {
      ASSERT_EQ(occupied[k].z, host.occupied[k].z) << "cell " << k;
      ASSERT_EQ(occupied[k].begin, host.occupied[k].begin) << "cell " << k;
      ASSERT_EQ(occupied[k].column, host.occupied[k].column) << "cell " << k;
    }
    EXPECT_EQ(first_cell, host.first_cell);
  }
};

std::vector<Eigen::Vector3f> randomCloud(size_t n, float extent, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent, extent);
  std::vector<Eigen::Vector3f> p(n);
  for (auto& x : p) x = Eigen::Vector3f(u(rng), u(rng), 0.3f * u(rng));
  return p;
}

TEST_F(CellGridGpuTest, EqualsTheHostGridOnSparseAndDenseClouds) {
  expectSameGrid(randomCloud(3000, 1.0f, 1), 0.2);   // a few points a cell
  expectSameGrid(randomCloud(20000, 0.5f, 2), 0.4);  // hundreds a cell
  expectSameGrid(randomCloud(5000, 40.0f, 3), 0.3);  // mostly alone, far from the origin
}

TEST_F(CellGridGpuTest, EqualsTheHostGridOnCellFacesAndForTinyClouds) {
  std::vector<Eigen::Vector3f> faces;  // every coordinate a multiple of the cell (0.1)
  for (int x = -6; x <= 6; ++x)
    for (int y = -6; y <= 6; ++y) faces.emplace_back(0.1f * x, 0.1f * y, 0.05f * (x % 3));
  expectSameGrid(faces, 0.2);
  expectSameGrid({Eigen::Vector3f(0.3f, -0.2f, 5.0f)}, 0.5);
  expectSameGrid({}, 0.5);
}

TEST_F(CellGridGpuTest, TheHostBuiltGridIsTheSame) {
  const std::vector<Eigen::Vector3f> cloud = randomCloud(2000, 1.0f, 6);
  std::vector<Eigen::Vector4f> padded(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) padded[i] << cloud[i], 1.0f;
  const Buffer positions = uploadBuffer(context(), padded, "test.positions");
  const DeviceCellGrid on_host = CellGridBuilderGpu(context(), GridBuild::Host)
                                     .build(positions, static_cast<uint32_t>(cloud.size()), 0.2);
  const DeviceCellGrid on_device = buildOnDevice(cloud, 0.2);
  ASSERT_EQ(on_host.cells, on_device.cells);
  std::vector<uint32_t> a(on_host.first_cell.size() / 4), b(a.size());
  on_host.first_cell.downloadSpan(std::span<uint32_t>(a));
  on_device.first_cell.downloadSpan(std::span<uint32_t>(b));
  EXPECT_EQ(a, b);
}

TEST_F(CellGridGpuTest, RefusesWhatTheHostGridRefuses) {
  std::vector<Eigen::Vector3f> cloud = randomCloud(100, 1.0f, 4);
  cloud[42].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(buildOnDevice(cloud, 0.2), std::invalid_argument);
  cloud[42] = Eigen::Vector3f(1e6f, 0, 0);  // 10^7 cells of 0.1 from the origin
  EXPECT_THROW(buildOnDevice(cloud, 0.2), std::invalid_argument);
  EXPECT_THROW(buildOnDevice(randomCloud(10, 1.0f, 5), 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace semap::gpu::crf

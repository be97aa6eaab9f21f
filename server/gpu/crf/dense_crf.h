// The 3-D dense CRF as one call: what `semap crf`, the benchmark and the mapping pipeline
// use. Points are first put in a spatial (Morton) order, so that a point's neighbours are
// near it in memory — on a map the input order follows keyframes and pixel rows, and
// gathering neighbours scattered over the whole array costs more than the arithmetic — then
// both kernels' graphs are built and the mean-field runs — on a Vulkan device (graphs in C++
// only without truncation), or on the CPU's cores (crf_cpu.h) — and Q comes back in the
// input's order.
#pragma once

#include <array>
#include <chrono>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gpu/compute_path.h"
#include "gpu/crf/crf_gpu.h"
#include "gpu/crf/crf_graph_gpu.h"
#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"

namespace semap::gpu {
class Context;
struct DeviceInfo;
}  // namespace semap::gpu

namespace semap::gpu::crf {

// Where the CRF runs (gpu/compute_path.h).
using CrfPath = ComputePath;
inline constexpr const auto& kCrfPathNames = kComputePathNames;
using gpu::pathDescription;
using gpu::runsOnCpu;

struct DenseCrfReport {
  double order_ms = 0;         // spatial ordering (wall)
  double graph_ms = 0;         // both graphs (wall, including host work)
  double graph_device_ms = 0;  // their device time; 0 when built in C++
  bool graph_on_gpu = false;
  bool on_cpu = false;       // the CPU path ran (crf_cpu.h)
  double iterations_ms = 0;  // device time of the iterations (wall on the CPU)
  double total_ms = 0;       // wall, from input to output
  uint64_t edges[2] = {0, 0};
};

// `order` such that order[k] is the input index of the k-th point along a Morton curve over
// cells of edge `cell` (ties by index).
std::vector<uint32_t> mortonOrder(const std::vector<Eigen::Vector3f>& position, double cell);
CrfInput permuted(const CrfInput& input, const std::vector<uint32_t>& order);

class DenseCrf {
 public:
  // `options` with bandwidths resolved (CrfOptions::resolved). `edge_array_bytes` lowers the
  // graphs' per-slice limit below the device's (0 = none; tests use it).
  DenseCrf(Context& context, int classes, const CrfOptions& options, uint64_t edge_array_bytes = 0);
  // On the CPU's cores.
  explicit DenseCrf(const CrfOptions& options);
  // The plain C++ reference (crf_reference.h) on the same spatially ordered points: the
  // specification the other two are tested against.
  static DenseCrf reference(const CrfOptions& options);
  DenseCrf(DenseCrf&&) noexcept;
  ~DenseCrf();
  // Q, N x classes in the input's order.
  std::vector<float> run(const CrfInput& input, DenseCrfReport* report = nullptr);
  // The same, freeing the input once it is in spatial order: 32 MB less at the peak for a
  // 400 k-point cloud of 14 classes.
  std::vector<float> run(CrfInput&& input, DenseCrfReport* report = nullptr);
  // On a cloud already in device memory, in its own order (a device gathers neighbours from
  // its cache as well from any order: no spatial sort); Q stays on the device, rows as the
  // cloud's. Needs the device and truncated kernels (radius_sigmas > 0). Fills the report's
  // graph and iteration parts.
  Buffer runOnDevice(
      const DeviceCloud& cloud, DenseCrfReport& report,
      std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now());

 private:
  struct OnDevice;
  // `release`: the input itself, to free (or null).
  std::vector<float> run(const CrfInput& input, CrfInput* release, DenseCrfReport* report);
  // Q of `sorted` (spatial order) in that order; fills the report's graph and iteration parts.
  std::vector<float> runOnDevice(const CrfInput& sorted, DenseCrfReport& report);
  std::vector<float> runOnCpu(const CrfInput& sorted, DenseCrfReport& report) const;

  CrfOptions options_;
  std::unique_ptr<OnDevice> device_;  // null on the CPU
  bool reference_ = false;            // on the CPU: the reference, not crf_cpu.h
};

}  // namespace semap::gpu::crf

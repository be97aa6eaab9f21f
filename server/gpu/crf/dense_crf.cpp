#include "gpu/crf/dense_crf.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "core/parallel.h"
#include "gpu/crf/crf_cpu.h"
#include "gpu/device_info.h"

namespace semap::gpu::crf {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// The 21 low bits of v spread to every third bit.
uint64_t spreadBits(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

}  // namespace

std::vector<uint32_t> mortonOrder(const std::vector<Eigen::Vector3f>& position, double cell) {
  const size_t n = position.size();
  if (n == 0) return {};
  if (!(cell > 0)) throw std::invalid_argument("crf: Morton cell must be positive");
  Eigen::Vector3f low = position[0];
  for (const auto& p : position) low = low.cwiseMin(p);
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      uint64_t code = 0;
      for (int a = 0; a < 3; ++a) {
        // Clamped to 21 bits: a map wider than 2^21 cells only loses locality, not points.
        const double c = std::clamp(std::floor((position[i][a] - low[a]) / cell), 0.0, 2097151.0);
        code |= spreadBits(static_cast<uint64_t>(c)) << a;
      }
      keyed[i] = {code, static_cast<uint32_t>(i)};
    }
  });
  parallelSort(keyed);
  std::vector<uint32_t> order(n);
  for (size_t k = 0; k < n; ++k) order[k] = keyed[k].second;
  return order;
}

CrfInput permuted(const CrfInput& in, const std::vector<uint32_t>& order) {
  CrfInput out;
  out.classes = in.classes;
  const size_t m = static_cast<size_t>(in.classes);
  out.position = std::vector<Eigen::Vector3f>(order.size());
  out.normal = std::vector<Eigen::Vector3f>(order.size());
  out.probability = std::vector<float>(order.size() * m);
  parallelFor(order.size(), [&](size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) {
      out.position[k] = in.position[order[k]];
      out.normal[k] = in.normal[order[k]];
      std::copy_n(&in.probability[order[k] * m], m, &out.probability[k * m]);
    }
  });
  return out;
}

struct DenseCrf::OnDevice {
  OnDevice(Context& on, int classes, const CrfOptions& options, uint64_t edge_array_bytes)
      : context(on),
        iterations(on, classes, options, edge_array_bytes),
        graphs(on, edge_array_bytes) {}
  Context& context;
  CrfGpu iterations;
  CrfGraphBuilderGpu graphs;
};

DenseCrf::DenseCrf(Context& context, int classes, const CrfOptions& options,
                   uint64_t edge_array_bytes)
    : options_(options),
      device_(std::make_unique<OnDevice>(context, classes, options, edge_array_bytes)) {}

DenseCrf::DenseCrf(const CrfOptions& options) : options_(options) {}

DenseCrf DenseCrf::reference(const CrfOptions& options) {
  DenseCrf crf(options);
  crf.reference_ = true;
  return crf;
}

DenseCrf::DenseCrf(DenseCrf&&) noexcept = default;
DenseCrf::~DenseCrf() = default;

std::vector<float> DenseCrf::run(const CrfInput& in, DenseCrfReport* report) {
  return run(in, nullptr, report);
}

std::vector<float> DenseCrf::run(CrfInput&& in, DenseCrfReport* report) {
  return run(in, &in, report);
}

std::vector<float> DenseCrf::run(const CrfInput& in, CrfInput* release, DenseCrfReport* report) {
  DenseCrfReport r;
  const auto start = std::chrono::steady_clock::now();
  const size_t n = in.size(), m = static_cast<size_t>(in.classes);
  if (in.normal.size() != n || in.probability.size() != n * m)
    throw std::invalid_argument("crf: inconsistent input sizes");
  // Cells of the smaller kernel's reach: neighbours then lie a few cells away on the curve.
  const double theta = std::min(options_.theta_pn, options_.theta_ps);
  const std::vector<uint32_t> order = mortonOrder(in.position, std::max(theta, 1e-12));
  const CrfInput sorted = permuted(in, order);
  if (release != nullptr) *release = CrfInput{};  // `in` is gone from here on
  r.order_ms = msSince(start);
  const std::vector<float> q_sorted = device_ ? runOnDevice(sorted, r) : runOnCpu(sorted, r);
  std::vector<float> q(n * m);
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) std::copy_n(&q_sorted[k * m], m, &q[order[k] * m]);
  });
  r.total_ms = msSince(start);
  if (report != nullptr) *report = r;
  return q;
}

std::vector<float> DenseCrf::runOnDevice(const CrfInput& sorted, DenseCrfReport& r) {
  const auto graph_start = std::chrono::steady_clock::now();
  r.graph_on_gpu = options_.radius_sigmas > 0;
  if (!r.graph_on_gpu) {
    const NeighbourGraph g1 = buildNeighbourGraph(sorted, options_, 1);
    const NeighbourGraph g2 = buildNeighbourGraph(sorted, options_, 2);
    r.graph_ms = msSince(graph_start);
    r.edges[0] = g1.index.size(), r.edges[1] = g2.index.size();
    CrfTimings timings;
    std::vector<float> q = device_->iterations.run(sorted, g1, g2, &timings);
    r.iterations_ms = timings.iterations_ms;
    return q;
  }
  const DeviceCloud cloud = DeviceCloud::upload(device_->context, sorted);
  const Buffer q = runOnDevice(cloud, r, graph_start);
  return CrfGpu::download(q, cloud.points, cloud.classes);
}

Buffer DenseCrf::runOnDevice(const DeviceCloud& cloud, DenseCrfReport& r,
                             std::chrono::steady_clock::time_point graph_start) {
  if (!device_) throw std::logic_error("crf: a CPU DenseCrf has no device");
  if (!(options_.radius_sigmas > 0))
    throw std::invalid_argument("crf on a device cloud: needs radius_sigmas > 0");
  r.graph_on_gpu = true;
  double device_ms = 0;
  const DeviceGraph g1 = device_->graphs.build(cloud, options_, 1, &device_ms);
  r.graph_device_ms += device_ms;
  const DeviceGraph g2 = device_->graphs.build(cloud, options_, 2, &device_ms);
  r.graph_device_ms += device_ms;
  r.graph_ms = msSince(graph_start);
  r.edges[0] = g1.edges, r.edges[1] = g2.edges;
  CrfTimings timings;
  Buffer q = device_->iterations.run(cloud, g1, g2, &timings);
  r.iterations_ms = timings.iterations_ms;
  return q;
}

std::vector<float> DenseCrf::runOnCpu(const CrfInput& sorted, DenseCrfReport& r) const {
  r.on_cpu = true;
  const auto graph_start = std::chrono::steady_clock::now();
  auto graph = reference_ ? buildNeighbourGraph : buildGraphCpu;
  const NeighbourGraph g1 = graph(sorted, options_, 1);
  const NeighbourGraph g2 = graph(sorted, options_, 2);
  r.graph_ms = msSince(graph_start);
  r.edges[0] = g1.index.size(), r.edges[1] = g2.index.size();
  const auto iterations_start = std::chrono::steady_clock::now();
  std::vector<float> q =
      reference_ ? meanField(sorted, options_, g1, g2) : meanFieldCpu(sorted, options_, g1, g2);
  r.iterations_ms = msSince(iterations_start);
  return q;
}

}  // namespace semap::gpu::crf

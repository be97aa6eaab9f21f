// GpuSemanticMap::regularise on the map's own device: the CRF's cloud gathered from the
// blocks' buffers, the cell grids and graphs built there, the mean field run there, and the
// labels written back into the blocks (shaders/crf_map.comp). The region's points come from
// the host's runs (a whole-map run) or from the device itself (a regional run,
// map/crf_region_device.h); no point data crosses.
#include <algorithm>
#include <chrono>

#include "gpu/recorder.h"
#include "map/gpu_semantic_map.h"
#include "shaders/crf_map.h"

namespace semap::map {
namespace {

// Must match `Push` in shaders/crf_map.comp.
struct CrfMapPush {
  uint32_t count, block_first, block_count;
};

constexpr uint32_t kWorkgroupSize = 64;

}  // namespace

void GpuSemanticMap::regulariseOnDevice(const gpu::crf::CrfOptions& options,
                                        gpu::crf::DenseCrfReport& report,
                                        const DeviceRegion& region, bool regional) {
  const auto start = std::chrono::steady_clock::now();
  const uint32_t m = options_.classes;
  if (!crf_gather_) {
    const uint32_t wg = std::min(kWorkgroupSize, context_.info().max_workgroup_invocations);
    for (uint32_t mode : {0u, 1u})
      (mode == 0 ? crf_gather_ : crf_scatter_) = std::make_unique<gpu::Pipeline>(
          context_, gpu::PipelineDesc{"crf_map", crf_map, 12, sizeof(CrfMapPush), {wg, mode, m}});
  }
  const uint32_t n = region.points;
  const gpu::Buffer& members = region.members;
  const gpu::Buffer& replaced = region.replace;
  gpu::crf::DeviceCloud cloud;
  cloud.points = n;
  cloud.classes = m;
  const uint64_t rows = std::max<uint64_t>(n, 1);
  auto deviceBuffer = [&](uint64_t bytes, const char* name) {
    return gpu::Buffer(context_, bytes, gpu::MemoryUsage::Device, name);
  };
  cloud.position = deviceBuffer(16 * rows, "crf_map.position");
  cloud.normal = deviceBuffer(16 * rows, "crf_map.normal");
  cloud.probability = deviceBuffer(4ull * cloud.stride() * rows, "crf_map.probability");
  cloud.log_p = deviceBuffer(4ull * cloud.stride() * rows, "crf_map.log_p");

  // Every block's dispatch looks at every member and takes its own: the members come from the
  // device, in no per-block ranges the host knows.
  auto record = [&](gpu::Recorder& recorder, const gpu::Pipeline& pass, const gpu::Buffer& q) {
    for (size_t b = 0; b < blocks_.size() && n > 0; ++b) {
      const Block& block = blocks_[b];
      const CrfMapPush push{n, static_cast<uint32_t>(uint64_t{block_points_} * b), block.count};
      recorder.dispatch(
          pass,
          {gpu::read(members), gpu::read(block.world_position), gpu::read(block.world_normal),
           gpu::read(block.log_probability), gpu::readWrite(cloud.position),
           gpu::readWrite(cloud.normal), gpu::readWrite(cloud.probability),
           gpu::readWrite(cloud.log_p), gpu::read(q), gpu::readWrite(block.crf_label),
           gpu::readWrite(block.crf_confidence), gpu::read(replaced)},
          push, gpu::Grid::linear((n + kWorkgroupSize - 1) / kWorkgroupSize, context_.info()));
    }
  };
  gpu::Recorder gathering(context_);
  record(gathering, *crf_gather_, replaced);  // Q is not read yet: any buffer binds
  gathering.submitAndWait();

  gpu::Buffer q = deviceBuffer(16, "crf_map.q");
  if (n > 0)
    q = gpu::crf::DenseCrf(context_, static_cast<int>(m), options).runOnDevice(cloud, report);

  // Labels not replaced: the fused ones, except, in a regional run, those an earlier run
  // covered, which keep its labels.
  gpu::Recorder scattering(context_);
  for (size_t b = 0; b < blocks_.size(); ++b) {
    const Block& block = blocks_[b];
    const uint64_t first = uint64_t{block_points_} * b;
    const uint64_t from =
        regional ? std::clamp<uint64_t>(crf_covered_, first, first + block.count) - first : 0;
    if (from >= block.count) continue;
    scattering.copy(block.label, 4 * from, block.crf_label, 4 * from, 4 * (block.count - from));
    scattering.copy(block.confidence, 4 * from, block.crf_confidence, 4 * from,
                    4 * (block.count - from));
  }
  record(scattering, *crf_scatter_, q);
  scattering.submitAndWait();
  report.on_cpu = false;
  report.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace semap::map

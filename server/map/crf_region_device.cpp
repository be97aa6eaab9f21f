#include "map/crf_region_device.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "gpu/context.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/crf_region.h"

namespace semap::map {
namespace {

// Must match `Push` in shaders/crf_region.comp.
struct RegionPush {
  uint32_t first, count, block_first, first_new, records;
  float reach;
};

constexpr uint32_t kWorkgroupSize = 256;
constexpr uint32_t kNeighbourCells = 125;  // 5 x 5 x 5: two rings around a cell

}  // namespace

CrfRegionFinder::CrfRegionFinder(gpu::Context& context)
    : context_(context), sort_(context), scan_(context, gpu::ElementType::U32) {
  const uint32_t wg = std::min(kWorkgroupSize, context.info().max_workgroup_invocations);
  for (uint32_t mode = 0; mode < 6; ++mode)
    passes_[mode] = std::make_unique<gpu::Pipeline>(
        context, gpu::PipelineDesc{"crf_region", crf_region, 12, sizeof(RegionPush), {wg, mode}});
}

CrfRegionFinder::~CrfRegionFinder() = default;

DeviceRegion CrfRegionFinder::upload(gpu::Context& context, std::span<const uint32_t> members,
                                     const std::vector<bool>& replace) {
  std::vector<uint32_t> flags(std::max<size_t>(members.size(), 1), 0);
  for (size_t k = 0; k < members.size(); ++k) flags[k] = replace[k] ? 1 : 0;
  std::vector<uint32_t> padded(members.begin(), members.end());
  if (padded.empty()) padded.push_back(0);
  return {gpu::uploadBuffer(context, padded, "crf_region.members"),
          gpu::uploadBuffer(context, flags, "crf_region.replace"),
          static_cast<uint32_t>(members.size())};
}

// Long because its two submissions share the buffers and bindings: the first finds the new
// cells (the host then sizes their dilation from the count), the second the region.
DeviceRegion CrfRegionFinder::find(std::span<const uint32_t> candidates, uint64_t first_new,
                                   double reach, std::span<const WorldBlock> blocks) {
  if (!(reach > 0) || !std::isfinite(reach))
    throw std::invalid_argument("changed region: the reach must be positive");
  if (blocks.empty()) throw std::invalid_argument("changed region: a map without blocks");
  const auto n = static_cast<uint32_t>(candidates.size());
  const auto new_from = static_cast<uint32_t>(
      std::lower_bound(candidates.begin(), candidates.end(), first_new) - candidates.begin());
  const uint32_t fresh = n - new_from;
  auto buffer = [&](uint64_t bytes, const char* name) {
    return gpu::Buffer(context_, std::max<uint64_t>(bytes, 16), gpu::MemoryUsage::Device, name);
  };
  const gpu::Buffer candidate =
      n > 0
          ? gpu::uploadBuffer(context_, std::vector<uint32_t>(candidates.begin(), candidates.end()),
                              "crf_region.candidates")
          : buffer(16, "crf_region.candidates");
  const gpu::Buffer keys = buffer(8ull * n, "crf_region.keys");
  const uint64_t new_records = sort_.sortedLength(fresh);
  const gpu::Buffer fresh_records = buffer(16 * new_records, "crf_region.new_records");
  // Exactly the new records: the scan runs over the whole array.
  const gpu::SplitArray starts(context_, std::max<uint64_t>(fresh, 1), 4, "crf_region.starts");
  const gpu::SplitArray in_region(context_, std::max<uint64_t>(n, 1), 4, "crf_region.in_region");
  if (starts.chunks() != 1 || in_region.chunks() != 1)
    throw std::invalid_argument("changed region: too many points for one storage binding");
  const gpu::Buffer replace_of = buffer(4ull * n, "crf_region.replace_of");
  const gpu::Buffer counts = buffer(16, "crf_region.counts");
  const gpu::Buffer status = buffer(16, "crf_region.status");
  gpu::Buffer cells = buffer(16ull * std::max(fresh, 1u), "crf_region.cells");
  gpu::Buffer dilated = buffer(16, "crf_region.dilated");
  DeviceRegion region;
  region.members = buffer(4ull * n, "crf_region.members");
  region.replace = buffer(4ull * n, "crf_region.replace");
  auto dispatch = [&](gpu::Recorder& recorder, int mode, const gpu::Buffer& world, RegionPush push,
                      uint64_t threads) {
    recorder.dispatch(
        *passes_[mode],
        {gpu::read(candidate), gpu::read(world), gpu::readWrite(keys),
         gpu::readWrite(fresh_records), gpu::readWrite(starts.chunk(0)), gpu::readWrite(cells),
         gpu::readWrite(dilated), gpu::readWrite(in_region.chunk(0)), gpu::readWrite(replace_of),
         gpu::write(region.members), gpu::write(region.replace), gpu::readWrite(status)},
        push, gpu::Grid::linear((threads + kWorkgroupSize - 1) / kWorkgroupSize, context_.info()));
  };
  const float cell = static_cast<float>(reach);
  const gpu::Buffer& any_world = *blocks.front().world_position;  // for passes that read none

  gpu::Recorder finding(context_);
  finding.fill(status, 0);
  finding.fill(fresh_records, 0xffffffffu);  // the sort's padding
  for (const WorldBlock& block : blocks) {
    const auto lo = static_cast<uint32_t>(
        std::lower_bound(candidates.begin(), candidates.end(), block.first) - candidates.begin());
    const auto hi = static_cast<uint32_t>(
        std::lower_bound(candidates.begin(), candidates.end(), block.first + block.count) -
        candidates.begin());
    if (hi > lo)
      dispatch(finding, 0, *block.world_position,
               {lo, hi - lo, static_cast<uint32_t>(block.first), new_from, 0, cell}, hi - lo);
  }
  sort_.record(finding, fresh_records, new_records);
  if (fresh > 0) {
    dispatch(finding, 1, any_world, {0, fresh, 0, 0, 0, cell}, fresh);
    scan_.record(finding, starts, &counts, 0);
    dispatch(finding, 2, any_world, {0, fresh, 0, 0, 0, cell}, fresh);
  }
  finding.submitAndWait();
  uint32_t found[2] = {0, 0};
  counts.downloadSpan(std::span<uint32_t>(found, 1));
  status.downloadSpan(std::span<uint32_t>(found + 1, 1));
  if (found[1] != 0)
    throw std::invalid_argument(
        "changed region: the map spans more than 2^20 cells of the CRF's reach along an axis");
  const uint32_t distinct = fresh > 0 ? found[0] : 0;

  const uint64_t dilated_records = sort_.sortedLength(uint64_t{distinct} * kNeighbourCells);
  dilated = buffer(16 * dilated_records, "crf_region.dilated");
  gpu::Recorder choosing(context_);
  dispatch(choosing, 3, any_world,
           {0, distinct, 0, 0, static_cast<uint32_t>(dilated_records), cell}, dilated_records);
  sort_.record(choosing, dilated, dilated_records);
  if (n > 0) {
    dispatch(choosing, 4, any_world, {0, n, 0, 0, static_cast<uint32_t>(dilated_records), cell}, n);
    scan_.record(choosing, in_region, &status, 4);
    dispatch(choosing, 5, any_world, {0, n, 0, 0, 0, cell}, n);
  }
  choosing.submitAndWait();
  uint32_t size[2] = {0, 0};
  status.downloadSpan(std::span<uint32_t>(size, 2));
  region.points = n > 0 ? size[1] : 0;
  return region;
}

}  // namespace semap::map

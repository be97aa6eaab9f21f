#include "gpu/ops/sort.h"

#include <algorithm>
#include <bit>
#include <stdexcept>

#include "gpu/buffer.h"
#include "gpu/context.h"
#include "gpu/recorder.h"
#include "shaders/sort_bitonic.h"

namespace semap::gpu {
namespace {

// Must match `Push` in shaders/sort_bitonic.comp.
struct SortPush {
  uint32_t k, j, pairs;
};

constexpr uint32_t kRecordBytes = 16;

}  // namespace

SortOp::SortOp(Context& context) : context_(context) {
  const DeviceInfo& device = context.info();
  // Two records a thread in shared memory; 256 threads where the device allows.
  workgroup_size_ = std::bit_floor(
      std::min<uint32_t>({256u, device.max_workgroup_invocations, device.max_workgroup_size[0],
                          device.max_compute_shared_memory / (2 * kRecordBytes)}));
  auto make = [&](uint32_t mode) {
    return std::make_unique<Pipeline>(
        context,
        PipelineDesc{"sort_bitonic", sort_bitonic, 1, sizeof(SortPush), {workgroup_size_, mode}});
  };
  step_ = make(0);
  tile_ = make(1);
  tile_steps_ = make(2);
}

SortOp::~SortOp() = default;

uint64_t SortOp::sortedLength(uint64_t count) const {
  return std::max<uint64_t>(std::bit_ceil(std::max<uint64_t>(count, 1)), 2 * workgroup_size_);
}

void SortOp::record(Recorder& recorder, const Buffer& records, uint64_t length) const {
  const uint64_t tile = 2 * workgroup_size_;
  if (length != sortedLength(length))
    throw std::invalid_argument("sort: length must be a power of two of at least one tile");
  if (length > (uint64_t{1} << 31) || records.size() < length * kRecordBytes)
    throw std::invalid_argument("sort: " + std::to_string(length) +
                                " records do not fit the buffer or 32-bit indices");
  const auto pairs = static_cast<uint32_t>(length / 2);
  const Grid groups = Grid::linear(pairs / workgroup_size_, context_.info());
  recorder.dispatch(*tile_, {readWrite(records)}, SortPush{0, 0, pairs}, groups);
  for (uint64_t k = 2 * tile; k <= length; k *= 2) {
    for (uint64_t j = k / 2; j >= tile; j /= 2)
      recorder.dispatch(*step_, {readWrite(records)},
                        SortPush{static_cast<uint32_t>(k), static_cast<uint32_t>(j), pairs},
                        groups);
    recorder.dispatch(*tile_steps_, {readWrite(records)},
                      SortPush{static_cast<uint32_t>(k), 0, pairs}, groups);
  }
}

}  // namespace semap::gpu

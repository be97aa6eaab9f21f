#include "gpu/ops/world_points.h"

#include <algorithm>

#include "gpu/context.h"
#include "gpu/recorder.h"
#include "shaders/world_points.h"

namespace semap::gpu {
namespace {

struct WorldPointsPush {
  uint32_t count, keyframes;
};

// One point per thread, as in fusion.
constexpr uint32_t kWorkgroupSize = 64;

}  // namespace

WorldPointsOp::WorldPointsOp(Context& context)
    : context_(context),
      workgroup_size_(std::min(kWorkgroupSize, context.info().max_workgroup_invocations)) {
  pipeline_ = std::make_unique<Pipeline>(
      context,
      PipelineDesc{"world_points", world_points, 6, sizeof(WorldPointsPush), {workgroup_size_}});
}

void WorldPointsOp::record(Recorder& recorder, const WorldPointsIo& io) {
  if (io.count == 0 || io.keyframes == 0) return;
  const uint64_t groups = (io.count + workgroup_size_ - 1) / workgroup_size_;
  recorder.dispatch(*pipeline_,
                    {read(*io.keyframe), read(*io.position), read(*io.normal), read(*io.transforms),
                     write(*io.world_position), write(*io.world_normal)},
                    WorldPointsPush{io.count, io.keyframes}, Grid::linear(groups, context_.info()));
}

}  // namespace semap::gpu

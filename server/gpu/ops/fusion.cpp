#include "gpu/ops/fusion.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gpu/context.h"
#include "gpu/recorder.h"
#include "shaders/fuse_labels.h"

namespace semap::gpu {
namespace {

// Must match `Push` in shaders/fuse_labels.comp.
struct FusionPush {
  uint32_t first, count, classes, width, height;
  float fx, fy, cx_half, cy_half, near, occlusion_sigmas;
  uint32_t keyframes;
};

// One point per thread; 64 threads fill a wavefront on every GPU and keep lavapipe's
// per-workgroup overhead small.
constexpr uint32_t kWorkgroupSize = 64;

}  // namespace

std::vector<float> logScoreTable(float eps) {
  std::vector<float> table(256);
  for (int q = 0; q < 256; ++q)
    table[q] = static_cast<float>(
        std::log(std::max(static_cast<double>(q) / 255.0, static_cast<double>(eps))));
  return table;
}

FuseLabelsOp::FuseLabelsOp(Context& context)
    : context_(context),
      workgroup_size_(std::min(kWorkgroupSize, context.info().max_workgroup_invocations)) {}

const Pipeline& FuseLabelsOp::pipeline(uint32_t classes) {
  std::unique_ptr<Pipeline>& slot = pipelines_[classes];
  if (!slot)
    slot = std::make_unique<Pipeline>(
        context_,
        PipelineDesc{
            "fuse_labels", fuse_labels, 10, sizeof(FusionPush), {workgroup_size_, classes}});
  return *slot;
}

void FuseLabelsOp::record(Recorder& recorder, const FusionPoints& points,
                          const FusionObservation& v) {
  if (points.first >= points.count) return;
  if (v.classes == 0 || v.width == 0 || v.height == 0 || v.keyframes == 0)
    throw std::invalid_argument("fusion: empty observation");
  const uint64_t pixels = uint64_t{v.width} * v.height;
  if (v.scores->size() < pixels * v.classes || v.inverse_depth->size() < pixels * 4 ||
      v.inverse_depth_sigma->size() < pixels * 4 ||
      v.transforms->size() < uint64_t{v.keyframes} * 48 || v.log_table->size() < 256 * 4)
    throw std::invalid_argument("fusion: an observation buffer is smaller than its dimensions say");
  if (points.log_probability->size() < uint64_t{points.count} * v.classes * 4)
    throw std::invalid_argument("fusion: log-probability buffer too small for the points");
  const FusionPush push{
      points.first, points.count, v.classes,   v.width, v.height,           v.fx,
      v.fy,         v.cx + 0.5f,  v.cy + 0.5f, v.near,  v.occlusion_sigmas, v.keyframes};
  const uint64_t groups = (points.count - points.first + workgroup_size_ - 1) / workgroup_size_;
  recorder.dispatch(
      pipeline(v.classes),
      {read(*points.keyframe), read(*points.position), readWrite(*points.log_probability),
       write(*points.label), write(*points.confidence), read(*v.transforms), read(*v.inverse_depth),
       read(*v.inverse_depth_sigma), read(*v.scores), read(*v.log_table)},
      push, Grid::linear(groups, context_.info()));
}

}  // namespace semap::gpu

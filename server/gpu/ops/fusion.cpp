#include "gpu/ops/fusion.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gpu/context.h"
#include "gpu/recorder.h"
#include "shaders/fuse_labels.h"
#include "shaders/fuse_labels_subgroup.h"

namespace semap::gpu {
namespace {

// Must match `Push` in shaders/fuse_labels.comp.
struct FusionPush {
  std::array<float, 12> observer_from_keyframe;  // three vec4 rows
  uint32_t first, end, width, height;
  float fx, fy, cx_half, cy_half, near, occlusion_sigmas;
  uint32_t max_groups_x;
};

constexpr uint32_t kSelect = 0, kUpdate = 1, kGrid = 2;  // MODE in the shader
constexpr uint64_t kScratchHeader = 16;                  // count and three workgroup counts

// One point per thread; 256 threads are whole wavefronts on every GPU, and on lavapipe
// measured a little faster than 64 (40.5 against 43.4 ms for the 1.6 M-point benchmark).
constexpr uint32_t kWorkgroupSize = 256;

}  // namespace

std::vector<float> logScoreTable(float eps) {
  std::vector<float> table(256);
  for (int q = 0; q < 256; ++q)
    table[q] = static_cast<float>(
        std::log(std::max(static_cast<double>(q) / 255.0, static_cast<double>(eps))));
  return table;
}

std::vector<FusionRun> fusionRuns(std::span<const uint32_t> keyframe_of_point,
                                  std::span<const float> transforms, uint32_t first) {
  std::vector<FusionRun> runs;
  const size_t keyframes = transforms.size() / 12;
  for (size_t p = first; p < keyframe_of_point.size();) {
    const uint32_t kf = keyframe_of_point[p];
    size_t end = p + 1;
    while (end < keyframe_of_point.size() && keyframe_of_point[end] == kf) ++end;
    if (kf < keyframes) {
      FusionRun run{static_cast<uint32_t>(p), static_cast<uint32_t>(end - p), {}};
      std::copy_n(&transforms[12 * size_t{kf}], 12, run.observer_from_keyframe.begin());
      runs.push_back(run);
    }
    p = end;
  }
  return runs;
}

FusionScratch::FusionScratch(Context& context, uint32_t points)
    : points_(points),
      buffer_(context, kScratchHeader + 8ull * std::max<uint32_t>(points, 1), MemoryUsage::Device,
              "fusion.observed") {}

FuseLabelsOp::FuseLabelsOp(Context& context, KernelVariant variant)
    : context_(context),
      variant_(variant != KernelVariant::Auto   ? variant
               : context.info().subgroup_ballot ? KernelVariant::Subgroup
                                                : KernelVariant::SharedMemory),
      workgroup_size_(std::min(kWorkgroupSize, context.info().max_workgroup_invocations)) {
  if (variant_ == KernelVariant::Subgroup && !context.info().subgroup_ballot)
    throw std::invalid_argument("fusion: the subgroup variant needs subgroup ballots");
}

const Pipeline& FuseLabelsOp::pipeline(uint32_t classes, uint32_t mode) {
  std::unique_ptr<Pipeline>& slot = pipelines_[{classes, mode}];
  if (!slot)
    slot = std::make_unique<Pipeline>(
        context_, PipelineDesc{"fuse_labels",
                               variant_ == KernelVariant::Subgroup
                                   ? std::span<const uint32_t>(fuse_labels_subgroup)
                                   : std::span<const uint32_t>(fuse_labels),
                               9,
                               sizeof(FusionPush),
                               {workgroup_size_, classes, mode}});
  return *slot;
}

void FuseLabelsOp::record(Recorder& recorder, const FusionPoints& points,
                          const FusionObservation& v, std::span<const FusionRun> runs,
                          const FusionScratch& scratch) {
  uint64_t tested = 0;
  for (const FusionRun& run : runs) {
    if (uint64_t{run.first} + run.count > points.count)
      throw std::invalid_argument("fusion: a run goes past the block's points");
    tested += run.count;
  }
  if (tested == 0) return;
  if (tested > scratch.points())
    throw std::invalid_argument("fusion: " + std::to_string(tested) +
                                " points in the runs, the scratch holds " +
                                std::to_string(scratch.points()));
  if (v.classes == 0 || v.width == 0 || v.height == 0)
    throw std::invalid_argument("fusion: empty observation");
  const uint64_t pixels = uint64_t{v.width} * v.height;
  if (v.scores->size() < pixels * v.classes || v.inverse_depth->size() < pixels * 4 ||
      v.inverse_depth_sigma->size() < pixels * 4 || v.log_table->size() < 256 * 4)
    throw std::invalid_argument("fusion: an observation buffer is smaller than its dimensions say");
  if (points.log_probability->size() < uint64_t{points.count} * v.classes * 4 ||
      points.position->size() < uint64_t{points.count} * 16)
    throw std::invalid_argument("fusion: a point buffer is too small for the points");
  FusionPush push{{},
                  0,
                  0,
                  v.width,
                  v.height,
                  v.fx,
                  v.fy,
                  v.cx + 0.5f,
                  v.cy + 0.5f,
                  v.near,
                  v.occlusion_sigmas,
                  context_.info().max_workgroup_count[0]};
  const Buffer& observed = scratch.buffer();
  const std::initializer_list<Binding> bindings{
      read(*points.position), readWrite(*points.log_probability),
      write(*points.label),   write(*points.confidence),
      read(*v.inverse_depth), read(*v.inverse_depth_sigma),
      read(*v.scores),        read(*v.log_table),
      readWrite(observed)};
  recorder.fill(observed, 0, 0, 4);  // the count
  for (const FusionRun& run : runs) {
    if (run.count == 0) continue;
    push.observer_from_keyframe = run.observer_from_keyframe;
    push.first = run.first;
    push.end = run.first + run.count;
    const uint64_t groups = (run.count + workgroup_size_ - 1) / workgroup_size_;
    recorder.dispatch(pipeline(v.classes, kSelect), bindings, push,
                      Grid::linear(groups, context_.info()));
  }
  recorder.dispatch(pipeline(v.classes, kGrid), bindings, push, Grid{});
  recorder.dispatchIndirect(pipeline(v.classes, kUpdate), bindings, push, observed, 4);
}

}  // namespace semap::gpu

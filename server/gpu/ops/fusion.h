// Label fusion on the GPU (shaders/fuse_labels.comp): one observing keyframe's class scores
// added into the log-probabilities of the points of a block that it sees. The op knows
// buffers and numbers, not keyframes: the map module prepares them, as runs of points that
// share a keyframe and so a transform into the observer's camera (one selecting dispatch
// per run, the transform a push constant: lavapipe gathers every per-point load lane by
// lane), then one update of the points selected, sized on the device (an indirect dispatch).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "gpu/buffer.h"
#include "gpu/ops/tiled.h"
#include "gpu/pipeline.h"

namespace semap::gpu {

class Context;
class Recorder;

// A block of map points, structure of arrays (see map/gpu_semantic_map.h).
struct FusionPoints {
  const Buffer* position = nullptr;         // vec4 per point, in its keyframe's frame
  const Buffer* log_probability = nullptr;  // float x classes per point, point-major
  const Buffer* label = nullptr;            // uint32 per point
  const Buffer* confidence = nullptr;       // float per point
  uint32_t count = 0;
};

// Points [first, first + count) of a block, all of one keyframe, and that keyframe's
// transform into the observer's camera. Points outside every run are left as they are.
struct FusionRun {
  uint32_t first = 0, count = 0;
  std::array<float, 12> observer_from_keyframe{};  // 3x4 row-major (a Sim3)
};

// Runs of the consecutive points from `first` on that share a keyframe: `keyframe_of_point`
// indexes `transforms` (12 floats per keyframe); points of a keyframe past its end are left
// out (as the reference leaves them).
std::vector<FusionRun> fusionRuns(std::span<const uint32_t> keyframe_of_point,
                                  std::span<const float> transforms, uint32_t first = 0);

// Points nearer than this along z count as behind the observing camera.
inline constexpr float kFusionNear = 1e-3f;
// Tolerance of the occlusion test, in sigmas of the observer's inverse depth.
inline constexpr float kOcclusionSigmas = 3.0f;

// The observing keyframe.
struct FusionObservation {
  const Buffer* inverse_depth = nullptr;        // float per pixel; <= 0 where unknown
  const Buffer* inverse_depth_sigma = nullptr;  // float per pixel
  const Buffer* scores = nullptr;     // uint8 per pixel and class (H x W x M), padded to 4 bytes
  const Buffer* log_table = nullptr;  // 256 floats: log(max(q / 255, eps)); see logScoreTable
  uint32_t width = 0, height = 0, classes = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  float near = kFusionNear;
  float occlusion_sigmas = kOcclusionSigmas;
};

// log(max(q / 255, eps)) for q = 0..255: the only logarithms fusion uses, so the GPU and the
// C++ reference add exactly the same numbers.
std::vector<float> logScoreTable(float eps);

// The op's working memory: the list of observed points. Reusable from one recording to the
// next (the recorder orders its uses), but it must outlive the recordings it is in.
class FusionScratch {
 public:
  FusionScratch(Context& context, uint32_t points);
  uint32_t points() const { return points_; }  // the most points one record() may test
  const Buffer& buffer() const { return buffer_; }

 private:
  uint32_t points_;
  Buffer buffer_;  // count, update workgroups (x, y, z), then (point, pixel) per point
};

class FuseLabelsOp {
 public:
  // Subgroup appends observed points with ballots (needs subgroup_ballot), SharedMemory with
  // a workgroup counter; Auto takes the first the device has.
  explicit FuseLabelsOp(Context& context, KernelVariant variant = KernelVariant::Auto);
  KernelVariant variant() const { return variant_; }
  // Throws std::invalid_argument for a run beyond the points, more points in the runs than
  // `scratch` holds, or buffers smaller than stated.
  void record(Recorder& recorder, const FusionPoints& points, const FusionObservation& view,
              std::span<const FusionRun> runs, const FusionScratch& scratch);

 private:
  // The pass (MODE in the shader) specialised for a class count, built on first use (a
  // shader compile).
  const Pipeline& pipeline(uint32_t classes, uint32_t mode);

  Context& context_;
  KernelVariant variant_;
  uint32_t workgroup_size_;
  std::map<std::pair<uint32_t, uint32_t>, std::unique_ptr<Pipeline>> pipelines_;
};

}  // namespace semap::gpu

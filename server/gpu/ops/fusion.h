// Label fusion on the GPU (shaders/fuse_labels.comp): one observing keyframe's class scores
// added into the log-probabilities of every point of a block that it sees. The op knows
// buffers and numbers, not keyframes: the map module prepares them.
#pragma once

#include <cstdint>
#include <map>
#include <memory>

#include "gpu/buffer.h"
#include "gpu/pipeline.h"

namespace semap::gpu {

class Context;
class Recorder;

// A block of map points, structure of arrays (see map/gpu_semantic_map.h).
struct FusionPoints {
  const Buffer* keyframe = nullptr;         // uint32 per point: index into the transform table
  const Buffer* position = nullptr;         // vec4 per point, in its keyframe's frame
  const Buffer* log_probability = nullptr;  // float x classes per point, point-major
  const Buffer* label = nullptr;            // uint32 per point
  const Buffer* confidence = nullptr;       // float per point
  uint32_t count = 0;
  uint32_t first = 0;  // points [first, count) are fused; those before it are left as they are
};

// The observing keyframe.
struct FusionObservation {
  const Buffer* transforms =
      nullptr;             // 12 floats per keyframe: observer_from_keyframe, 3x4 row-major
  uint32_t keyframes = 0;  // entries in `transforms`
  const Buffer* inverse_depth = nullptr;        // float per pixel; <= 0 where unknown
  const Buffer* inverse_depth_sigma = nullptr;  // float per pixel
  const Buffer* scores = nullptr;     // uint8 per pixel and class (H x W x M), padded to 4 bytes
  const Buffer* log_table = nullptr;  // 256 floats: log(max(q / 255, eps)); see logScoreTable
  uint32_t width = 0, height = 0, classes = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  float near = 1e-3f;             // points nearer than this along z count as behind
  float occlusion_sigmas = 3.0f;  // tolerance of the occlusion test, in sigmas of inverse depth
};

// log(max(q / 255, eps)) for q = 0..255: the only logarithms fusion uses, so the GPU and the
// C++ reference add exactly the same numbers.
std::vector<float> logScoreTable(float eps);

class FuseLabelsOp {
 public:
  explicit FuseLabelsOp(Context& context);
  void record(Recorder& recorder, const FusionPoints& points, const FusionObservation& view);

 private:
  // The kernel specialised for a class count, built on first use (a shader compile).
  const Pipeline& pipeline(uint32_t classes);

  Context& context_;
  uint32_t workgroup_size_;
  std::map<uint32_t, std::unique_ptr<Pipeline>> pipelines_;
};

}  // namespace semap::gpu

// World positions and normals of a block of map points from the keyframe pose table
// (shaders/world_points.comp).
#pragma once

#include <cstdint>
#include <memory>

#include "gpu/buffer.h"
#include "gpu/pipeline.h"

namespace semap::gpu {

class Context;
class Recorder;

struct WorldPointsIo {
  const Buffer* keyframe = nullptr;    // uint32 per point
  const Buffer* position = nullptr;    // vec4 per point, keyframe frame
  const Buffer* normal = nullptr;      // vec4 per point, keyframe frame
  const Buffer* transforms = nullptr;  // 12 floats per keyframe: world_from_keyframe, 3x4
  uint32_t keyframes = 0;
  const Buffer* world_position = nullptr;  // vec4 per point (w = 0 where the keyframe has no pose)
  const Buffer* world_normal = nullptr;    // vec4 per point
  uint32_t count = 0;
};

class WorldPointsOp {
 public:
  explicit WorldPointsOp(Context& context);
  void record(Recorder& recorder, const WorldPointsIo& io);

 private:
  Context& context_;
  uint32_t workgroup_size_;
  std::unique_ptr<Pipeline> pipeline_;
};

}  // namespace semap::gpu

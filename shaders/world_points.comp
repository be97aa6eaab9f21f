#version 450
// World positions and normals of map points from their keyframes' poses: a pose-graph
// update rewrites only the (small) pose table and reruns this kernel; the points, stored in
// their keyframes' frames, never change.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer Keyframes { uint keyframe_of_point[]; };
layout(std430, binding = 1) readonly buffer Positions { vec4 position_in_keyframe[]; };
layout(std430, binding = 2) readonly buffer Normals { vec4 normal_in_keyframe[]; };
// world_from_keyframe for every keyframe: 12 floats, a 3x4 row-major matrix (Sim3); all
// zero for a keyframe without a pose.
layout(std430, binding = 3) readonly buffer Transforms { float transform[]; };
layout(std430, binding = 4) writeonly buffer WorldPositions { vec4 world_position[]; };
layout(std430, binding = 5) writeonly buffer WorldNormals { vec4 world_normal[]; };

layout(push_constant) uniform Push {
  uint count;      // points in this block
  uint keyframes;  // entries in `transform`
} pc;

void main() {
  const uint p = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (p >= pc.count) return;
  const uint kf = keyframe_of_point[p];
  if (kf >= pc.keyframes) {
    world_position[p] = vec4(0.0, 0.0, 0.0, 0.0);  // w = 0: no pose
    world_normal[p] = vec4(0.0);
    return;
  }
  const uint t = kf * 12u;
  const mat3 a = transpose(mat3(transform[t + 0], transform[t + 1], transform[t + 2],
                                transform[t + 4], transform[t + 5], transform[t + 6],
                                transform[t + 8], transform[t + 9], transform[t + 10]));
  const vec3 translation = vec3(transform[t + 3], transform[t + 7], transform[t + 11]);
  if (a == mat3(0.0)) {  // no pose: a Sim3's rotation part is never zero
    world_position[p] = vec4(0.0);
    world_normal[p] = vec4(0.0);
    return;
  }
  world_position[p] = vec4(a * position_in_keyframe[p].xyz + translation, 1.0);
  const vec3 n = a * normal_in_keyframe[p].xyz;  // the Sim3 scale cancels in normalize
  const float length_n = length(n);
  world_normal[p] = vec4(length_n > 0.0 ? n / length_n : vec3(0.0), 0.0);
}

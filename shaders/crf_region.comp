#version 450
// The region a regional CRF run covers, found on the device (map/crf_region_device.h;
// map::changedRegion is the reference): cells of edge `reach`, the new points' cells, and
// every candidate within one ring of them replaced, within two kept as context.
//   MODE 0 (per candidate of a block): its cell key (as a sort record);
//   then the new candidates' records are sorted (gpu/ops/sort.h);
//   MODE 1 (per sorted new record): 1 where a cell begins (scanned next);
//   MODE 2 (per sorted new record): each distinct new cell, once;
//   MODE 3 (per distinct new cell and offset of the 5 x 5 x 5 around it): a record of the
//          cell at that offset with its ring (Chebyshev distance); sorted next, by key then ring;
//   MODE 4 (per candidate): its nearest ring, by binary search: 1 if it is in the region;
//          1 in `replace` if that ring is at most 1 (scanned next);
//   MODE 5 (per candidate in the region): the region's members and replace flags, in order.
// Keys pack x, y, z (each offset by 2^20, 21 bits) into a record's first two words.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Candidates { uint candidate[]; };  // map indices
layout(std430, binding = 1) readonly buffer WorldPositions { vec4 world_position[]; };  // a block
layout(std430, binding = 2) buffer Keys { uvec2 key[]; };           // per candidate
layout(std430, binding = 3) buffer NewRecords { uvec4 new_record[]; };  // the new candidates'
layout(std430, binding = 4) buffer Starts { uint start[]; };         // then their scan
layout(std430, binding = 5) buffer Cells { uvec4 new_cell[]; };      // distinct new cells
layout(std430, binding = 6) buffer Dilated { uvec4 dilated[]; };     // key, ring
layout(std430, binding = 7) buffer InRegion { uint in_region[]; };   // per candidate, scanned
layout(std430, binding = 8) buffer Replace { uint replace_of[]; };   // per candidate
layout(std430, binding = 9) writeonly buffer Members { uint member[]; };
layout(std430, binding = 10) writeonly buffer MemberReplace { uint member_replace[]; };
// [0]: 1 where a cell lies beyond the keys' range; [1]: the region's size (the scan's total).
layout(std430, binding = 11) buffer Status { uint status[]; };

layout(push_constant) uniform Push {
  uint first;        // MODE 0: the block's first candidate; others: 0
  uint count;        // the items of this pass
  uint block_first;  // MODE 0: the block's first map index
  uint first_new;    // MODE 0: the first new candidate
  uint records;      // MODE 3: the dilated sort's length (padding past 125 x count); MODE 4:
                     // the dilated records to search
  float reach;
} pc;

const int OFFSET = 1 << 20;

uvec2 pack(ivec3 c) {
  const uvec3 k = uvec3((c + OFFSET) & ((1 << 21) - 1));
  return uvec2((k.x << 10) | (k.y >> 11), (k.y << 21) | k.z);
}

ivec3 unpack(uvec2 r) {
  const uvec3 k = uvec3(r.x >> 10, ((r.x & 0x3ffu) << 11) | (r.y >> 21), r.y & 0x1fffffu);
  return ivec3(k) - OFFSET;
}

void cellKey(uint k) {
  const vec3 p = world_position[candidate[k] - pc.block_first].xyz;
  precise vec3 scaled = p / pc.reach;
  const vec3 c = floor(scaled);
  if (any(greaterThanEqual(abs(c), vec3(float(OFFSET))))) {
    atomicOr(status[0], 1u);
    return;
  }
  const uvec2 packed = pack(ivec3(c));
  key[k] = packed;
  if (k >= pc.first_new) new_record[k - pc.first_new] = uvec4(packed, 0u, 0u);
}

bool less(uvec4 a, uvec2 b) {
  return a.x < b.x || (a.x == b.x && a.y < b.y);
}

void nearestRing(uint k) {
  const uvec2 target = key[k];
  uint low = 0, high = pc.records;  // the first dilated record not before the target
  while (low < high) {
    const uint mid = (low + high) / 2;
    if (less(dilated[mid], target)) low = mid + 1; else high = mid;
  }
  const bool found = low < pc.records && dilated[low].xy == target;
  in_region[k] = found ? 1u : 0u;
  replace_of[k] = found && dilated[low].z <= 1u ? 1u : 0u;
}

void main() {
  const uint i = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (MODE == 0) {
    if (i < pc.count) cellKey(pc.first + i);
  } else if (MODE == 1) {
    if (i < pc.count) start[i] = i == 0 || new_record[i].xy != new_record[i - 1].xy ? 1u : 0u;
  } else if (MODE == 2) {
    if (i < pc.count && (i == 0 || new_record[i].xy != new_record[i - 1].xy))
      new_cell[start[i]] = new_record[i];
  } else if (MODE == 3) {
    if (i < pc.records) {
      if (i >= pc.count * 125u) {
        dilated[i] = uvec4(0xffffffffu);
        return;
      }
      const uint cell = i / 125u, o = i % 125u;
      const ivec3 d = ivec3(int(o / 25u), int(o / 5u % 5u), int(o % 5u)) - 2;
      const uint ring = uint(max(abs(d.x), max(abs(d.y), abs(d.z))));
      dilated[i] = uvec4(pack(unpack(new_cell[cell].xy) + d), ring, 0u);
    }
  } else if (MODE == 4) {
    if (i < pc.count) nearestRing(i);
  } else if (i < pc.count) {
    // After the scan a candidate is in the region where its offset and the next differ (the
    // last one: where its offset is below the total, in status[1]).
    const uint next = i + 1 == pc.count ? status[1] : in_region[i + 1];
    if (in_region[i] != next) {
      member[in_region[i]] = candidate[i];
      member_replace[in_region[i]] = replace_of[i];
    }
  }
}

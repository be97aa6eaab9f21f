// A frame's brightness against its keyframe's: frame intensity = gain * keyframe intensity +
// offset (LSD-SLAM's affine brightness). The tracker estimates it per frame, and the depth
// filter compares keyframe samples with the frame's in the frame's brightness.
#pragma once

namespace semap::slam {

struct AffineBrightness {
  float gain = 1.0f;
  float offset = 0.0f;

  // A keyframe intensity as the frame sees it.
  float apply(float keyframe_intensity) const { return gain * keyframe_intensity + offset; }
};

}  // namespace semap::slam

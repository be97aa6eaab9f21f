// A CPU ray caster for the synthetic scenes: colour (2x2 supersampled), and from the ray
// through each pixel's centre the depth, class label, surface normal and whether it sees a
// moving box, so labels, depth and motion agree exactly at object borders. Deterministic: the
// same scene and pose give the same bytes. A camera with lens distortion is rendered through
// it, as a real lens shows the scene: each pixel sees the ray the distortion maps to it.
#pragma once

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/transform.h"
#include "synth/scene.h"

namespace semap::synth {

struct RenderOptions {
  int supersampling = 2;    // colour samples per pixel along each axis (1 = none)
  float exposure_gain = 1;  // multiplies the colour (simulated auto exposure)
  unsigned threads = 0;     // 0 = one per hardware thread

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("supersampling", self.supersampling);
    visit("exposure_gain", self.exposure_gain);
    visit("threads", self.threads);
  }
  void validate() const;
};

struct RenderedFrame {
  cv::Mat rgb;     // CV_8UC3, in OpenCV's BGR channel order
  cv::Mat depth;   // CV_32F, depth along the optical axis in metres; 0 where nothing was hit
  cv::Mat label;   // CV_8U, class index in the scene's class set
  cv::Mat normal;  // CV_32FC3, unit surface normal in the world frame; 0 for the sky
  cv::Mat moving;  // CV_8U, 255 where the pixel sees a moving box (traffic), else 0
};

RenderedFrame render(const Scene& scene, const PinholeCamera& camera, const SE3& world_from_camera,
                     const RenderOptions& options = {});

}  // namespace semap::synth

// An image pyramid for direct methods: level 0 is the grey image (float, 0..255), each next
// level the 2x2 mean of the one before; per level the intensity and its central-difference
// gradient interleaved (I, dI/dx, dI/dy), so one bilinear fetch gives all three.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"

namespace semap {

struct PyramidLevel {
  cv::Mat image;               // CV_32F
  cv::Mat intensity_gradient;  // CV_32FC3: I, gx, gy (gradients 0 on the border)
  PinholeCamera camera;        // intrinsics at this level
};

class ImagePyramid {
 public:
  // `grey` is CV_32F whose size matches `camera` and divides by 2^(levels - 1). Without
  // `finest_gradient`, level 0's intensity_gradient is left empty (3.7 MB at 640 x 480) for
  // a frame that nothing reads there.
  ImagePyramid(const cv::Mat& grey, const PinholeCamera& camera, int levels,
               bool finest_gradient = true);

  int levels() const { return static_cast<int>(levels_.size()); }
  const PyramidLevel& level(int i) const { return levels_.at(static_cast<size_t>(i)); }
  bool hasFinestGradient() const { return !levels_.front().intensity_gradient.empty(); }
  // The same images (shared, not copied) without, or with, level 0's intensity_gradient.
  ImagePyramid withoutFinestGradient() const;
  ImagePyramid withFinestGradient() const;

 private:
  std::vector<PyramidLevel> levels_;
};

// Bilinear sample of a CV_32F / CV_32FC3 image at (x, y); the caller keeps (x, y) inside
// [0, cols - 1) x [0, rows - 1).
inline float sampleBilinear(const cv::Mat& image, float x, float y) {
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float dx = x - ix, dy = y - iy;
  const float* row0 = image.ptr<float>(iy) + ix;
  const float* row1 = image.ptr<float>(iy + 1) + ix;
  return (1 - dy) * ((1 - dx) * row0[0] + dx * row0[1]) + dy * ((1 - dx) * row1[0] + dx * row1[1]);
}

inline cv::Vec3f sampleBilinear3(const cv::Mat& image, float x, float y) {
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float dx = x - ix, dy = y - iy;
  const cv::Vec3f* row0 = image.ptr<cv::Vec3f>(iy) + ix;
  const cv::Vec3f* row1 = image.ptr<cv::Vec3f>(iy + 1) + ix;
  return (1 - dy) * ((1 - dx) * row0[0] + dx * row0[1]) + dy * ((1 - dx) * row1[0] + dx * row1[1]);
}

}  // namespace semap

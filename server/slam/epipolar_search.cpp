#include "slam/epipolar_search.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/image_pyramid.h"

namespace semap::slam {
namespace {

// Five samples along the line, as LSD-SLAM: wide enough to be distinctive on an edge,
// narrow enough to stay on one surface.
constexpr int kSamples = 5;
constexpr int kHalfSamples = kSamples / 2;
// Points this close to the camera plane (depth units) are treated as behind it.
constexpr float kMinDepth = 1e-3f;
// Disparity quantisation variance (pixels^2) with and without sub-pixel refinement.
constexpr float kSubpixelVariance = 0.05f;
constexpr float kWholePixelVariance = 0.5f;
// Positions searched at most (a stack buffer; max_search_length_px is clamped below it).
constexpr int kMaxPositions = 256;

Eigen::Vector2f project(const PinholeCamera& c, const Eigen::Vector3f& p) {
  return {static_cast<float>(c.fx) * p.x() / p.z() + static_cast<float>(c.cx),
          static_cast<float>(c.fy) * p.y() / p.z() + static_cast<float>(c.cy)};
}

bool inside(const cv::Mat& image, const Eigen::Vector2f& p) {
  // sampleBilinear reads (x + 1, y + 1).
  return p.x() >= 0 && p.y() >= 0 && p.x() < image.cols - 1.001f && p.y() < image.rows - 1.001f;
}

// Inverse depth at which keyframe ray `a` (rotated into the frame) projects to pixel m,
// solved on the coordinate where the line moves most.
float idepthAt(const StereoPair& pair, const Eigen::Vector3f& a, const Eigen::Vector2f& m,
               bool along_x) {
  const Eigen::Vector3f& t = pair.translation;
  if (along_x) {
    const float x =
        (m.x() - static_cast<float>(pair.camera.cx)) / static_cast<float>(pair.camera.fx);
    return (a.x() - x * a.z()) / (x * t.z() - t.x());
  }
  const float y = (m.y() - static_cast<float>(pair.camera.cy)) / static_cast<float>(pair.camera.fy);
  return (a.y() - y * a.z()) / (y * t.z() - t.y());
}

}  // namespace

StereoPair::StereoPair(const cv::Mat& keyframe_grey_, const cv::Mat& keyframe_gradient_,
                       const cv::Mat& frame_grey_, const PinholeCamera& camera_,
                       const SE3& frame_from_keyframe, AffineBrightness brightness_)
    : keyframe_grey(keyframe_grey_),
      keyframe_gradient(keyframe_gradient_),
      frame_grey(frame_grey_),
      camera(camera_),
      rotation(frame_from_keyframe.rotationMatrix().cast<float>()),
      translation(frame_from_keyframe.translation().cast<float>()),
      frame_centre(frame_from_keyframe.inverse().translation().cast<float>()),
      brightness(brightness_) {}

// Long because it is one pass of the stereo search, run for every pixel of every depth update:
// the steps read top to bottom in the order of the maths, and a dozen intermediate values
// (the epipolar direction, the reference samples, the search segment, the errors) flow
// from each step to the next.
StereoResult searchEpipolar(const StereoPair& pair, int u, int v, InverseDepthRange range,
                            const StereoOptions& options, StereoMatch* match) {
  const PinholeCamera& cam = pair.camera;
  const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const float cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);

  // Epipolar direction in the keyframe: from the pixel away from the frame's epipole.
  const Eigen::Vector3f& c = pair.frame_centre;
  Eigen::Vector2f epipolar((static_cast<float>(u) - cx) * c.z() - fx * c.x(),
                           (static_cast<float>(v) - cy) * c.z() - fy * c.y());
  const float epipolar_length2 = epipolar.squaredNorm();
  if (!(epipolar_length2 >= options.min_epipolar_length_px * options.min_epipolar_length_px))
    return StereoResult::kBadGeometry;
  epipolar /= std::sqrt(epipolar_length2);

  const cv::Vec3f g = pair.keyframe_gradient.at<cv::Vec3f>(v, u);
  const float gradient_along = g[1] * epipolar.x() + g[2] * epipolar.y();
  const float gradient2 = g[1] * g[1] + g[2] * g[2];
  if (gradient_along * gradient_along < options.min_epipolar_gradient2 ||
      gradient_along * gradient_along < options.min_epipolar_angle2 * gradient2)
    return StereoResult::kBadGeometry;

  // Reference samples along the line in the keyframe, in the frame's brightness.
  std::array<float, kSamples> reference;
  for (int k = 0; k < kSamples; ++k) {
    const Eigen::Vector2f p(static_cast<float>(u) + (k - kHalfSamples) * epipolar.x(),
                            static_cast<float>(v) + (k - kHalfSamples) * epipolar.y());
    if (!inside(pair.keyframe_grey, p)) return StereoResult::kOutOfImage;
    reference[k] = pair.brightness.apply(sampleBilinear(pair.keyframe_grey, p.x(), p.y()));
  }

  // The keyframe ray in the frame: a point of inverse depth d is at a + t d (homogeneous).
  const Eigen::Vector3f ray((static_cast<float>(u) - cx) / fx, (static_cast<float>(v) - cy) / fy,
                            1.0f);
  const Eigen::Vector3f a = pair.rotation * ray;
  const Eigen::Vector3f& t = pair.translation;
  if (t.z() < 0) range.max = std::min(range.max, 0.99f * (a.z() - kMinDepth) / -t.z());
  range.prior = std::clamp(range.prior, range.min, range.max);
  if (!(range.max > range.min) || a.z() + t.z() * range.min < kMinDepth)
    return StereoResult::kNoMatch;

  Eigen::Vector2f far_end = project(cam, a + t * range.min);
  Eigen::Vector2f near_end = project(cam, a + t * range.max);
  Eigen::Vector2f line = near_end - far_end;
  float length = line.norm();
  if (!(length > 1e-3f) || !std::isfinite(length)) return StereoResult::kBadGeometry;
  const Eigen::Vector2f direction = line / length;
  const bool cropped = length > options.max_search_length_px;
  if (cropped) {
    // Keep the stretch centred on the prior, inside the range.
    const float prior_at = (project(cam, a + t * range.prior) - far_end).dot(direction);
    const float start = std::clamp(prior_at - 0.5f * options.max_search_length_px, 0.0f,
                                   length - options.max_search_length_px);
    far_end += start * direction;
    length = options.max_search_length_px;
  }

  // The keyframe's one-pixel step along its line, seen in the frame (at the prior depth).
  const Eigen::Vector3f ray_next = ray + Eigen::Vector3f(epipolar.x() / fx, epipolar.y() / fy, 0);
  const Eigen::Vector2f step =
      project(cam, pair.rotation * ray_next + t * range.prior) - project(cam, a + t * range.prior);
  const float rescale = step.norm();
  if (!(rescale < options.max_rescale && rescale * options.max_rescale > 1.0f))
    return StereoResult::kBadGeometry;

  // Slide the five-sample window along the line one pixel at a time.
  const int positions = std::min(static_cast<int>(std::floor(length)) + 1, kMaxPositions);
  float best_error = INFINITY, second_error = INFINITY;
  int best = -1;
  std::array<float, kMaxPositions> errors;  // the first `positions` are read
  std::fill_n(errors.begin(), positions, INFINITY);
  for (int i = 0; i < positions; ++i) {
    const Eigen::Vector2f centre = far_end + static_cast<float>(i) * direction;
    if (!inside(pair.frame_grey, centre - kHalfSamples * step) ||
        !inside(pair.frame_grey, centre + kHalfSamples * step))
      continue;
    float error = 0;
    for (int k = 0; k < kSamples; ++k) {
      const Eigen::Vector2f p = centre + static_cast<float>(k - kHalfSamples) * step;
      const float d = sampleBilinear(pair.frame_grey, p.x(), p.y()) - reference[k];
      error += d * d;
    }
    errors[static_cast<size_t>(i)] = error;
    if (error < best_error) {
      best_error = error;
      best = i;
    }
  }
  if (best < 0) return StereoResult::kOutOfImage;
  // A best match at the end of a cropped stretch may be the slope of a minimum outside it.
  if (cropped && (best == 0 || best == positions - 1)) return StereoResult::kBadGeometry;
  if (best_error > options.max_match_error) return StereoResult::kNoMatch;
  for (int i = 0; i < positions; ++i)
    if (std::abs(i - best) > 1)
      second_error = std::min(second_error, errors[static_cast<size_t>(i)]);
  if (second_error < options.min_error_ratio * best_error) return StereoResult::kNoMatch;

  // Sub-pixel: the vertex of the parabola through the best error and its neighbours.
  float offset = 0;
  bool subpixel = false;
  if (best > 0 && best + 1 < positions) {
    const float before = errors[static_cast<size_t>(best - 1)];
    const float after = errors[static_cast<size_t>(best + 1)];
    const float curvature = before - 2 * best_error + after;
    if (std::isfinite(curvature) && curvature > 0) {
      offset = std::clamp(0.5f * (before - after) / curvature, -0.5f, 0.5f);
      subpixel = true;
    }
  }
  const Eigen::Vector2f matched = far_end + (static_cast<float>(best) + offset) * direction;
  const bool along_x = std::abs(direction.x()) > std::abs(direction.y());
  const float idepth = idepthAt(pair, a, matched, along_x);
  const float idepth_next = idepthAt(pair, a, matched + direction, along_x);
  if (!(idepth > 0) || !std::isfinite(idepth) || !std::isfinite(idepth_next))
    return StereoResult::kNoMatch;
  const float alpha = idepth_next - idepth;  // inverse depth per pixel of disparity

  // Disparity variance: pose error across an edge at an angle, image noise over the
  // gradient along the line, and quantisation.
  const float geometric =
      options.pose_error_px * options.pose_error_px * gradient2 / (gradient_along * gradient_along);
  float gradient_energy = 0;
  for (int k = 0; k + 1 < kSamples; ++k)
    gradient_energy += (reference[k + 1] - reference[k]) * (reference[k + 1] - reference[k]);
  const float photometric =
      4.0f * options.pixel_noise * options.pixel_noise / (gradient_energy + 1e-6f);
  const float quantisation = subpixel ? kSubpixelVariance : kWholePixelVariance;
  match->idepth = idepth;
  match->variance = alpha * alpha * (geometric + photometric + quantisation);
  return StereoResult::kMatched;
}

}  // namespace semap::slam

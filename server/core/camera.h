// Pinhole camera intrinsics (pixel units, principal point in pixel coordinates where the
// centre of the top-left pixel is (0, 0)) and OpenCV's radial-tangential lens distortion.
// project/unproject ignore the distortion: they describe the rectified image
// (core/rectifier.h turns a distorted image into one).
#pragma once

#include <Eigen/Core>
#include <array>
#include <nlohmann/json_fwd.hpp>
#include <optional>

namespace semap {

struct PinholeCamera {
  int width = 640;
  int height = 480;
  double fx = 525.0;  // focal length, pixels
  double fy = 525.0;
  double cx = 319.5;  // principal point, pixels
  double cy = 239.5;
  // OpenCV's (k1, k2, p1, p2, k3); all zero for a rectified or synthetic camera.
  std::array<double, 5> distortion{};

  // For options files (core/json_fields.h), with the keys of a calibration file (toJson).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("width", self.width);
    visit("height", self.height);
    visit("fx", self.fx);
    visit("fy", self.fy);
    visit("cx", self.cx);
    visit("cy", self.cy);
    visit("distortion", self.distortion);
  }

  bool hasDistortion() const {
    for (double d : distortion)
      if (d != 0) return true;
    return false;
  }
  // The same camera for an image scaled by `factor` (0.5 = half size), pixel centres kept.
  PinholeCamera scaled(double factor) const;

  // A camera of the given size with `horizontal_fov_deg` and the principal point centred.
  static PinholeCamera fromFieldOfView(int width, int height, double horizontal_fov_deg);
  // Its inverse: the horizontal field of view, degrees, of the pinhole (distortion aside).
  double horizontalFieldOfView() const;

  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const {
    return {fx * p_camera.x() / p_camera.z() + cx, fy * p_camera.y() / p_camera.z() + cy};
  }
  // The camera-frame point at pixel (u, v) with depth z (along the optical axis).
  Eigen::Vector3d unproject(double u, double v, double z) const {
    return {(u - cx) / fx * z, (v - cy) / fy * z, z};
  }

  // The lens model on normalised coordinates (x/z, y/z): where OpenCV's radial-tangential
  // distortion moves them.
  Eigen::Vector2d distortNormalised(const Eigen::Vector2d& undistorted) const;
  // The pixel of the distorted image at which the ray through normalised (x/z, y/z) lands.
  Eigen::Vector2d distortedPixel(const Eigen::Vector2d& normalised) const {
    const Eigen::Vector2d d = distortNormalised(normalised);
    return {fx * d.x() + cx, fy * d.y() + cy};
  }
  // The inverse: the normalised ray a distorted image's pixel (u, v) sees, by fixed-point
  // iteration to 1e-10 (nullopt where it does not converge: beyond where the model folds
  // back). Without distortion, ((u - cx) / fx, (v - cy) / fy).
  std::optional<Eigen::Vector2d> undistortedRay(double u, double v) const;

  void validate() const;  // throws std::invalid_argument naming the bad field
  // Throws std::invalid_argument unless the camera describes `width` x `height` images.
  void checkImageSize(int image_width, int image_height) const;
  // calib.json: {"width", "height", "fx", "fy", "cx", "cy", "distortion": [k1, k2, p1, p2, k3]}
  nlohmann::json toJson() const;
  static PinholeCamera fromJson(const nlohmann::json& json);
};

}  // namespace semap

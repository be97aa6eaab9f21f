#include "core/camera.h"

#include <Eigen/LU>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <string>

#include "core/json_fields.h"
#include "core/json_number.h"

namespace semap {

PinholeCamera PinholeCamera::fromFieldOfView(int width, int height, double horizontal_fov_deg) {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = 0.5 * width / std::tan(0.5 * horizontal_fov_deg * std::numbers::pi / 180.0);
  c.fy = c.fx;
  c.cx = 0.5 * width - 0.5;
  c.cy = 0.5 * height - 0.5;
  return c;
}

double PinholeCamera::horizontalFieldOfView() const {
  return 2 * std::atan(0.5 * width / fx) * 180.0 / std::numbers::pi;
}

PinholeCamera PinholeCamera::scaled(double factor) const {
  PinholeCamera c = *this;
  c.width = static_cast<int>(std::lround(width * factor));
  c.height = static_cast<int>(std::lround(height * factor));
  c.fx = fx * factor;
  c.fy = fy * factor;
  c.cx = (cx + 0.5) * factor - 0.5;
  c.cy = (cy + 0.5) * factor - 0.5;
  return c;
}

Eigen::Vector2d PinholeCamera::distortNormalised(const Eigen::Vector2d& p) const {
  const auto [k1, k2, p1, p2, k3] = distortion;
  const double x = p.x(), y = p.y(), r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

std::optional<Eigen::Vector2d> PinholeCamera::undistortedRay(double u, double v) const {
  const Eigen::Vector2d target((u - cx) / fx, (v - cy) / fy);
  if (!hasDistortion()) return target;
  const auto [k1, k2, p1, p2, k3] = distortion;
  // Newton's method from the undistorted guess, with the model's Jacobian. Where the
  // Jacobian's determinant is not positive the model has folded back (a wide view with strong
  // barrel distortion): two rays meet at one pixel, and there is no answer.
  Eigen::Vector2d p = target;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const double x = p.x(), y = p.y(), r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
    Eigen::Matrix2d jacobian;
    jacobian << radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x,
        2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y,
        2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y,
        radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
    if (!(jacobian.determinant() > 0)) return std::nullopt;
    const Eigen::Vector2d error = distortNormalised(p) - target;
    if (error.squaredNorm() < 1e-20) return p;
    p -= jacobian.inverse() * error;
    if (!p.allFinite()) return std::nullopt;
  }
  return std::nullopt;
}

void PinholeCamera::checkImageSize(int image_width, int image_height) const {
  if (image_width != width || image_height != height)
    throw std::invalid_argument("camera: calibration is for " + std::to_string(width) + "x" +
                                std::to_string(height) + " images, the input is " +
                                std::to_string(image_width) + "x" + std::to_string(image_height));
}

void PinholeCamera::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("camera: " + what); };
  if (width <= 0 || height <= 0) fail("width and height must be positive");
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy))
    fail("focal lengths fx, fy must be positive");
  if (!std::isfinite(cx) || !std::isfinite(cy)) fail("principal point cx, cy must be finite");
  for (double d : distortion)
    if (!std::isfinite(d)) fail("distortion coefficients must be finite");
}

nlohmann::json PinholeCamera::toJson() const { return json_fields::toJson(*this); }

PinholeCamera PinholeCamera::fromJson(const nlohmann::json& json) {
  if (!json.is_object()) throw std::invalid_argument("camera JSON: expected an object");
  PinholeCamera c;
  try {
    c.width = jsonInt(json.at("width"), "camera JSON: width");
    c.height = jsonInt(json.at("height"), "camera JSON: height");
    c.fx = json.at("fx").get<double>();
    c.fy = json.at("fy").get<double>();
    c.cx = json.at("cx").get<double>();
    c.cy = json.at("cy").get<double>();
    if (json.contains("distortion")) {
      const auto& d = json.at("distortion");
      if (!d.is_array() || d.size() > 5)
        throw std::invalid_argument(
            "camera JSON: distortion must be up to 5 numbers "
            "(k1, k2, p1, p2, k3)");
      for (size_t k = 0; k < d.size(); ++k) c.distortion[k] = d[k].get<double>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("camera JSON: ") + e.what());
  }
  c.validate();
  return c;
}

}  // namespace semap

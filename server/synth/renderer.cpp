#include "synth/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "core/parallel.h"

namespace semap::synth {
namespace {

// Rays start this far in front of the camera centre: nothing in a scene is closer.
constexpr float kNearM = 0.01f;

struct ScreenRect {
  float u0, v0, u1, v1;  // pixel bounds, inclusive
};

// Rays are culled and cast in the pinhole image of the same camera without its distortion
// (pixel = f * ray + c): there boxes project to rectangles. `extent` is the part of that
// image the distorted one sees: the image itself without distortion.
ScreenRect pinholeExtent(const PinholeCamera& camera) {
  if (!camera.hasDistortion())
    return {-1.f, -1.f, static_cast<float>(camera.width), static_cast<float>(camera.height)};
  ScreenRect r{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
               std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest()};
  auto add = [&](double u, double v) {
    if (const auto ray = camera.undistortedRay(u, v)) {
      const auto pu = static_cast<float>(camera.fx * ray->x() + camera.cx);
      const auto pv = static_cast<float>(camera.fy * ray->y() + camera.cy);
      r = {std::min(r.u0, pu), std::min(r.v0, pv), std::max(r.u1, pu), std::max(r.v1, pv)};
    }
  };
  // The border, half a pixel out (the sub-pixel samples' reach), bounds the inside for the
  // distortions a lens has (monotonic in the radius over the image).
  for (int u = 0; u <= camera.width; ++u) add(u - 0.5, -0.5), add(u - 0.5, camera.height - 0.5);
  for (int v = 0; v <= camera.height; ++v) add(-0.5, v - 0.5), add(camera.width - 0.5, v - 0.5);
  add(camera.cx, camera.cy);
  return {r.u0 - 1.f, r.v0 - 1.f, r.u1 + 1.f, r.v1 + 1.f};
}

// Conservative screen rectangle of every box in the pinhole image: only boxes whose rectangle
// contains a ray's pinhole pixel are tested for it. A box partly behind the camera covers the
// whole image; one wholly behind it is dropped.
std::vector<std::pair<int, ScreenRect>> cullBoxes(const Scene& scene, const PinholeCamera& camera,
                                                  const ScreenRect& full,
                                                  const Eigen::Matrix3f& camera_from_world,
                                                  const Eigen::Vector3f& eye) {
  std::vector<std::pair<int, ScreenRect>> visible;
  for (size_t i = 0; i < scene.boxes.size(); ++i) {
    const Box& box = scene.boxes[i];
    if (box.inward) {
      visible.emplace_back(static_cast<int>(i), full);
      continue;
    }
    ScreenRect r{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest()};
    int behind = 0;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3f local((corner & 1) ? 1.f : -1.f, (corner & 2) ? 1.f : -1.f,
                                  (corner & 4) ? 1.f : -1.f);
      const Eigen::Vector3f p =
          camera_from_world *
          (box.position() + box.world_from_box * local.cwiseProduct(box.half_size) - eye);
      if (p.z() <= kNearM) {
        ++behind;
        continue;
      }
      const float u = static_cast<float>(camera.fx) * p.x() / p.z() + static_cast<float>(camera.cx);
      const float v = static_cast<float>(camera.fy) * p.y() / p.z() + static_cast<float>(camera.cy);
      r = {std::min(r.u0, u), std::min(r.v0, v), std::max(r.u1, u), std::max(r.v1, v)};
    }
    if (behind == 8) continue;
    if (behind > 0) r = full;
    // Sub-pixel samples reach half a pixel beyond the centre.
    r = {r.u0 - 1.f, r.v0 - 1.f, r.u1 + 1.f, r.v1 + 1.f};
    if (r.u1 < full.u0 || r.v1 < full.v0 || r.u0 > full.u1 || r.v0 > full.v1) continue;
    visible.emplace_back(static_cast<int>(i), r);
  }
  return visible;
}

// The ray pixel (u, v) of the image sees: its camera-frame direction (z = 1), its world
// direction, and its pixel (pu, pv) in the pinhole image, where boxes are culled.
struct Ray {
  Eigen::Vector3f camera_direction, direction;
  float pu, pv;
};

class LensRays {
 public:
  LensRays(const PinholeCamera& camera, const Eigen::Matrix3f& world_from_camera)
      : camera_(camera),
        world_from_camera_(world_from_camera),
        inv_fx_(1.f / static_cast<float>(camera.fx)),
        inv_fy_(1.f / static_cast<float>(camera.fy)),
        cx_(static_cast<float>(camera.cx)),
        cy_(static_cast<float>(camera.cy)),
        distorted_(camera.hasDistortion()) {}

  // nullopt beyond where the lens model folds back.
  std::optional<Ray> through(float u, float v) const {
    Ray ray{Eigen::Vector3f((u - cx_) * inv_fx_, (v - cy_) * inv_fy_, 1.f), {}, u, v};
    if (distorted_) {
      const std::optional<Eigen::Vector2d> normalised = camera_.undistortedRay(u, v);
      if (!normalised) return std::nullopt;
      ray.camera_direction = Eigen::Vector3f(static_cast<float>(normalised->x()),
                                             static_cast<float>(normalised->y()), 1.f);
      ray.pu = static_cast<float>(camera_.fx * normalised->x() + camera_.cx);
      ray.pv = static_cast<float>(camera_.fy * normalised->y() + camera_.cy);
    }
    ray.direction = (world_from_camera_ * ray.camera_direction).normalized();
    return ray;
  }

  // The pinhole rows a row of pixels reaches, sub-pixel samples included.
  std::pair<float, float> pinholeRows(float v) const {
    if (!distorted_) return {v - 0.5f, v + 0.5f};
    float low = std::numeric_limits<float>::max(), high = std::numeric_limits<float>::lowest();
    for (int col = 0; col <= camera_.width; ++col)
      for (const float edge : {v - 0.5f, v + 0.5f})
        if (const auto ray = through(static_cast<float>(col) - 0.5f, edge)) {
          low = std::min(low, ray->pv);
          high = std::max(high, ray->pv);
        }
    return {low - 1.f, high + 1.f};  // the border's curve bulges less than a pixel between
  }

 private:
  const PinholeCamera& camera_;
  Eigen::Matrix3f world_from_camera_;
  float inv_fx_, inv_fy_, cx_, cy_;
  bool distorted_;
};

struct Sample {
  bool hit = false;
  Hit nearest;
};

Sample castRay(const Scene& scene, const std::vector<const std::pair<int, ScreenRect>*>& row_boxes,
               float u, float v, const Eigen::Vector3f& eye, const Eigen::Vector3f& direction) {
  Sample s;
  float best = std::numeric_limits<float>::max();
  for (const auto* entry : row_boxes) {
    const ScreenRect& r = entry->second;
    if (u < r.u0 || u > r.u1 || v < r.v0 || v > r.v1) continue;
    if (auto hit = intersect(scene.boxes[entry->first], eye, direction, kNearM, best)) {
      best = hit->t;
      s.hit = true;
      s.nearest = *hit;
    }
  }
  return s;
}

Eigen::Vector3f shade(const Scene& scene, const Sample& s, const Eigen::Vector3f& direction) {
  if (!s.hit) return scene.sky_label ? scene.skyColour(direction) : Eigen::Vector3f::Zero();
  const Material& m = scene.materials[s.nearest.material];
  const float diffuse = std::max(0.f, s.nearest.normal.dot(scene.light_direction));
  return shadeMaterial(m, s.nearest.u, s.nearest.v) *
         (scene.ambient + (1.f - scene.ambient) * diffuse);
}

}  // namespace

void RenderOptions::validate() const {
  if (supersampling < 1 || supersampling > 8)
    throw std::invalid_argument("render: supersampling must be in [1, 8]");
  if (!(exposure_gain > 0)) throw std::invalid_argument("render: exposure_gain must be positive");
}

RenderedFrame render(const Scene& scene, const PinholeCamera& camera, const SE3& world_from_camera,
                     const RenderOptions& options) {
  options.validate();
  camera.validate();
  const Eigen::Matrix3f world_from_camera_r = world_from_camera.rotationMatrix().cast<float>();
  const Eigen::Matrix3f camera_from_world = world_from_camera_r.transpose();
  const Eigen::Vector3f eye = world_from_camera.translation().cast<float>();
  const ScreenRect extent = pinholeExtent(camera);
  const auto visible = cullBoxes(scene, camera, extent, camera_from_world, eye);
  const uint8_t nothing = scene.sky_label.value_or(ClassSet::kVoid);

  RenderedFrame frame;
  frame.rgb.create(camera.height, camera.width, CV_8UC3);
  frame.depth.create(camera.height, camera.width, CV_32F);
  frame.label.create(camera.height, camera.width, CV_8U);
  frame.normal.create(camera.height, camera.width, CV_32FC3);
  frame.moving.create(camera.height, camera.width, CV_8U);
  const int ss = options.supersampling;
  const LensRays rays(camera, world_from_camera_r);

  parallelFor(
      static_cast<size_t>(camera.height),
      [&](size_t row_begin, size_t row_end) {
        std::vector<const std::pair<int, ScreenRect>*> row_boxes;
        for (size_t row = row_begin; row < row_end; ++row) {
          const auto v = static_cast<float>(row);
          const auto [row_low, row_high] = rays.pinholeRows(v);
          row_boxes.clear();
          for (const auto& entry : visible)
            if (row_high >= entry.second.v0 && row_low <= entry.second.v1)
              row_boxes.push_back(&entry);
          auto* rgb = frame.rgb.ptr<cv::Vec3b>(static_cast<int>(row));
          auto* depth = frame.depth.ptr<float>(static_cast<int>(row));
          auto* label = frame.label.ptr<uint8_t>(static_cast<int>(row));
          auto* normal = frame.normal.ptr<cv::Vec3f>(static_cast<int>(row));
          auto* moving = frame.moving.ptr<uint8_t>(static_cast<int>(row));
          for (int col = 0; col < camera.width; ++col) {
            const auto u = static_cast<float>(col);
            const std::optional<Ray> ray = rays.through(u, v);
            if (!ray) {  // beyond where the lens model folds back: nothing is seen there
              depth[col] = 0.f, label[col] = ClassSet::kVoid, moving[col] = 0;
              normal[col] = cv::Vec3f(0, 0, 0), rgb[col] = cv::Vec3b(0, 0, 0);
              continue;
            }
            const Eigen::Vector3f& d = ray->direction;
            const Sample centre = castRay(scene, row_boxes, ray->pu, ray->pv, eye, d);
            depth[col] = centre.hit ? centre.nearest.t / ray->camera_direction.norm() : 0.f;
            label[col] = centre.hit ? scene.materials[centre.nearest.material].label : nothing;
            moving[col] = centre.hit && centre.nearest.moving ? 255 : 0;
            normal[col] = centre.hit
                              ? cv::Vec3f(centre.nearest.normal.x(), centre.nearest.normal.y(),
                                          centre.nearest.normal.z())
                              : cv::Vec3f(0, 0, 0);
            Eigen::Vector3f colour = Eigen::Vector3f::Zero();
            if (ss == 1) {
              colour = shade(scene, centre, d);
            } else {
              for (int sy = 0; sy < ss; ++sy)
                for (int sx = 0; sx < ss; ++sx) {
                  const float su = u - 0.5f + (sx + 0.5f) / ss, sv = v - 0.5f + (sy + 0.5f) / ss;
                  const std::optional<Ray> sub = rays.through(su, sv);
                  if (!sub) continue;  // counts as black, as beyond the fold
                  colour +=
                      shade(scene, castRay(scene, row_boxes, sub->pu, sub->pv, eye, sub->direction),
                            sub->direction);
                }
              colour /= static_cast<float>(ss * ss);
            }
            colour = (colour * options.exposure_gain * 255.f).cwiseMin(255.f).cwiseMax(0.f);
            rgb[col] = cv::Vec3b(static_cast<uint8_t>(std::lround(colour.z())),
                                 static_cast<uint8_t>(std::lround(colour.y())),
                                 static_cast<uint8_t>(std::lround(colour.x())));
          }
        }
      },
      options.threads);
  return frame;
}

}  // namespace semap::synth

#include "synth/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/parallel.h"

namespace semap::synth {
namespace {

// Rays start this far in front of the camera centre: nothing in a scene is closer.
constexpr float kNearM = 0.01f;

struct ScreenRect {
  float u0, v0, u1, v1;  // pixel bounds, inclusive
};

// Conservative screen rectangle of every box: only boxes whose rectangle contains a pixel are
// tested for it. A box partly behind the camera covers the whole image; one wholly behind it
// is dropped.
std::vector<std::pair<int, ScreenRect>> cullBoxes(const Scene& scene, const PinholeCamera& camera,
                                                  const Eigen::Matrix3f& camera_from_world,
                                                  const Eigen::Vector3f& eye) {
  std::vector<std::pair<int, ScreenRect>> visible;
  const ScreenRect full{-1.f, -1.f, static_cast<float>(camera.width),
                        static_cast<float>(camera.height)};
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
    if (r.u1 < -1.f || r.v1 < -1.f || r.u0 > camera.width || r.v0 > camera.height) continue;
    visible.emplace_back(static_cast<int>(i), r);
  }
  return visible;
}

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
  const auto visible = cullBoxes(scene, camera, camera_from_world, eye);
  const uint8_t nothing = scene.sky_label.value_or(ClassSet::kVoid);

  RenderedFrame frame;
  frame.rgb.create(camera.height, camera.width, CV_8UC3);
  frame.depth.create(camera.height, camera.width, CV_32F);
  frame.label.create(camera.height, camera.width, CV_8U);
  frame.normal.create(camera.height, camera.width, CV_32FC3);
  frame.moving.create(camera.height, camera.width, CV_8U);
  const int ss = options.supersampling;
  const float inv_fx = 1.f / static_cast<float>(camera.fx),
              inv_fy = 1.f / static_cast<float>(camera.fy);
  const auto cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);

  auto rayThrough = [&](float u, float v, Eigen::Vector3f* camera_direction) {
    *camera_direction = Eigen::Vector3f((u - cx) * inv_fx, (v - cy) * inv_fy, 1.f);
    return Eigen::Vector3f((world_from_camera_r * *camera_direction).normalized());
  };

  parallelFor(
      static_cast<size_t>(camera.height),
      [&](size_t row_begin, size_t row_end) {
        std::vector<const std::pair<int, ScreenRect>*> row_boxes;
        for (size_t row = row_begin; row < row_end; ++row) {
          const auto v = static_cast<float>(row);
          row_boxes.clear();
          for (const auto& entry : visible)
            if (v + 0.5f >= entry.second.v0 && v - 0.5f <= entry.second.v1)
              row_boxes.push_back(&entry);
          auto* rgb = frame.rgb.ptr<cv::Vec3b>(static_cast<int>(row));
          auto* depth = frame.depth.ptr<float>(static_cast<int>(row));
          auto* label = frame.label.ptr<uint8_t>(static_cast<int>(row));
          auto* normal = frame.normal.ptr<cv::Vec3f>(static_cast<int>(row));
          auto* moving = frame.moving.ptr<uint8_t>(static_cast<int>(row));
          for (int col = 0; col < camera.width; ++col) {
            const auto u = static_cast<float>(col);
            Eigen::Vector3f dc;
            const Eigen::Vector3f d = rayThrough(u, v, &dc);
            const Sample centre = castRay(scene, row_boxes, u, v, eye, d);
            depth[col] = centre.hit ? centre.nearest.t / dc.norm() : 0.f;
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
                  Eigen::Vector3f sdc;
                  const Eigen::Vector3f sd = rayThrough(su, sv, &sdc);
                  colour += shade(scene, castRay(scene, row_boxes, su, sv, eye, sd), sd);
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

#include "synth/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "synth/texture.h"

namespace semap::synth {

uint16_t Scene::addMaterial(const Material& material) {
  materials.push_back(material);
  return static_cast<uint16_t>(materials.size() - 1);
}

void Scene::addBox(const Eigen::Vector3f& center, const Eigen::Vector3f& half_size,
                   uint16_t material, float yaw_rad, bool inward) {
  Box box;
  box.center = center;
  box.half_size = half_size;
  box.world_from_box = Eigen::AngleAxisf(yaw_rad, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  box.face_material.fill(material);
  box.inward = inward;
  addBox(box);
}

void Scene::addBox(Box box) {
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3f local((corner & 1) ? 1.f : -1.f, (corner & 2) ? 1.f : -1.f,
                                (corner & 4) ? 1.f : -1.f);
    bounds.extend(box.center + box.world_from_box * local.cwiseProduct(box.half_size));
  }
  boxes.push_back(box);
}

Eigen::Vector3f Scene::skyColour(const Eigen::Vector3f& direction) const {
  // A blue gradient towards the zenith with soft clouds: texture for tracking, and the same
  // colour for the same direction from anywhere (the sky is at infinity).
  const float elevation = std::clamp(direction.z(), -0.2f, 1.0f);
  const Eigen::Vector3f horizon(0.75f, 0.82f, 0.9f), zenith(0.3f, 0.5f, 0.85f);
  const Eigen::Vector3f base = horizon + (zenith - horizon) * std::sqrt(std::max(0.f, elevation));
  const float azimuth = std::atan2(direction.y(), direction.x());
  const float clouds = fractalNoise(azimuth * 6.0f, elevation * 12.0f, 4242u, 5);
  return base + Eigen::Vector3f::Constant(0.35f * std::max(0.f, clouds - 0.45f));
}

Scene Scene::at(double seconds) const {
  Scene moved = *this;
  for (Box& box : moved.boxes) box.displacement = box.velocity * static_cast<float>(seconds);
  return moved;
}

bool Scene::hasTraffic() const {
  return std::any_of(boxes.begin(), boxes.end(), [](const Box& b) { return b.moving(); });
}

std::optional<Hit> intersect(const Box& box, const Eigen::Vector3f& origin,
                             const Eigen::Vector3f& direction, float t_min, float t_max) {
  const Eigen::Vector3f o = box.world_from_box.transpose() * (origin - box.position());
  const Eigen::Vector3f d = box.world_from_box.transpose() * direction;
  float near = -std::numeric_limits<float>::infinity(),
        far = std::numeric_limits<float>::infinity();
  int near_axis = -1, far_axis = -1;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12f) {
      if (std::abs(o[a]) > box.half_size[a]) return std::nullopt;  // parallel and outside
      continue;
    }
    float t0 = (-box.half_size[a] - o[a]) / d[a];
    float t1 = (box.half_size[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > near) near = t0, near_axis = a;
    if (t1 < far) far = t1, far_axis = a;
  }
  if (near > far) return std::nullopt;
  const float t = box.inward ? far : near;
  const int axis = box.inward ? far_axis : near_axis;
  if (axis < 0 || !(t > t_min) || !(t < t_max)) return std::nullopt;

  const Eigen::Vector3f p = o + t * d;
  const bool positive_side = p[axis] > 0;
  Eigen::Vector3f local_normal = Eigen::Vector3f::Zero();
  local_normal[axis] = positive_side ? 1.f : -1.f;
  if (box.inward) local_normal = -local_normal;
  Hit hit;
  hit.t = t;
  hit.moving = box.moving();
  hit.normal = box.world_from_box * local_normal;
  hit.material = box.face_material[axis * 2 + (positive_side ? 1 : 0)];
  // Surface coordinates: the two other box axes, offset so that faces of different boxes
  // with the same material do not show the same texture.
  const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
  hit.u = p[ua] + box.center[ua] * 1.37f;
  hit.v = p[va] + box.center[va] * 1.71f;
  return hit;
}

Scene sceneByName(const std::string& name, uint32_t seed, bool traffic) {
  if (name == "indoor") {
    if (traffic) throw std::invalid_argument("the indoor scene has no traffic (outdoor has)");
    return indoorRoom(seed);
  }
  if (name == "outdoor") return outdoorStreet(seed, traffic);
  if (name == "board") {
    if (traffic) throw std::invalid_argument("the board scene has no traffic (outdoor has)");
    return calibrationBoard(seed);
  }
  if (name == "charuco") {
    if (traffic) throw std::invalid_argument("the charuco scene has no traffic (outdoor has)");
    return charucoBoard(seed);
  }
  throw std::invalid_argument("unknown scene '" + name +
                              "' (known: indoor, outdoor, board, charuco)");
}

}  // namespace semap::synth

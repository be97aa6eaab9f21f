// Synthetic scenes: oriented boxes with a material per face, a directional light, and for
// outdoor scenes a sky. Boxes are enough for rooms (an inward-facing box), furniture, streets,
// buildings, cars and people, and their ray intersection is exact and cheap.
// World frame: x and y horizontal, z up, metres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <opencv2/aruco/dictionary.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/class_set.h"
#include "synth/texture.h"

namespace semap::synth {

struct Box {
  Eigen::Vector3f center = Eigen::Vector3f::Zero();
  Eigen::Vector3f half_size = Eigen::Vector3f::Ones();  // half extents along the box's axes
  Eigen::Matrix3f world_from_box = Eigen::Matrix3f::Identity();  // rotation
  // Material index per face: -x, +x, -y, +y, -z, +z.
  std::array<uint16_t, 6> face_material{};
  bool inward = false;  // seen from inside (a room): rays hit the far side, normals point in
  // Traffic: a moving box travels at `velocity` (world, m/s); `displacement` is how far it has
  // gone at the rendered instant (Scene::at). Its texture travels with it.
  Eigen::Vector3f velocity = Eigen::Vector3f::Zero();
  Eigen::Vector3f displacement = Eigen::Vector3f::Zero();

  bool moving() const { return !velocity.isZero(); }
  Eigen::Vector3f position() const { return center + displacement; }  // where it is now
};

struct Hit {
  float t = 0;
  bool moving = false;     // the box hit is moving             // ray parameter: distance along the
                           // (unit) direction
  Eigen::Vector3f normal;  // world frame, facing the ray's origin side
  uint16_t material = 0;
  float u = 0, v = 0;  // surface coordinates on the face, metres
};

struct Scene {
  std::string name;
  ClassSet classes;
  std::vector<Material> materials;
  std::vector<Box> boxes;
  Eigen::Vector3f light_direction =
      Eigen::Vector3f(0.3f, -0.4f, 1.0f).normalized();  // to the light
  float ambient = 0.45f;  // share of light that reaches every surface regardless of its normal
  std::optional<uint8_t> sky_label;  // set for outdoor scenes: what a ray that hits nothing sees
  Eigen::AlignedBox3f bounds;        // of all boxes, for trajectories

  // Adds a material and returns its index.
  uint16_t addMaterial(const Material& material);
  // Adds a box with one material on every face (or per face).
  void addBox(const Eigen::Vector3f& center, const Eigen::Vector3f& half_size, uint16_t material,
              float yaw_rad = 0, bool inward = false);
  void addBox(Box box);

  // The colour the sky shows in direction `direction` (unit, world), linear RGB.
  Eigen::Vector3f skyColour(const Eigen::Vector3f& direction) const;
  // The scene `seconds` after the start: every moving box displaced by velocity x seconds.
  Scene at(double seconds) const;
  bool hasTraffic() const;
};

// Exact ray/box intersection: the nearest hit with t in (t_min, t_max), or nullopt.
std::optional<Hit> intersect(const Box& box, const Eigen::Vector3f& origin,
                             const Eigen::Vector3f& direction, float t_min, float t_max);

// Built-in scenes. Every class of the scene's class set appears in it.
Scene indoorRoom(uint32_t seed);  // nyu13: a furnished room
// camvid11: a street with buildings, parked cars, people. With `traffic`, cars drive ahead of
// and towards the camera, people walk and a cyclist rides; the rest of the scene is the same.
Scene outdoorStreet(uint32_t seed, bool traffic = false);
// A printed calibration board in a room (for `semap calibrate`): kBoardColumns x kBoardRows
// squares of kBoardSquareM, so (columns - 1) x (rows - 1) inner corners, at the world origin
// facing -y. Its classes are nyu13's, most of them absent.
inline constexpr int kBoardColumns = 10, kBoardRows = 8;
inline constexpr float kBoardSquareM = 0.04f;
Scene calibrationBoard(uint32_t seed);
// The same board as a ChArUco board (OpenCV's aruco module): its white squares hold markers of
// kCharucoMarkerM from kCharucoDictionary, so a view of part of the board still calibrates.
inline constexpr float kCharucoMarkerM = 0.03f;
inline constexpr int kCharucoDictionary = cv::aruco::DICT_4X4_50;
Scene charucoBoard(uint32_t seed);
// "indoor", "outdoor", "board" or "charuco"; throws std::invalid_argument listing the names
// otherwise, or for traffic in a scene that has none.
Scene sceneByName(const std::string& name, uint32_t seed, bool traffic = false);

}  // namespace semap::synth

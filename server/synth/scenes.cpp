// The built-in scenes. Sizes are those of real rooms and streets, in metres; `seed` moves
// furniture and vehicles a little and changes every texture, so seeds give different but
// equally plausible scenes.
#include <functional>
#include <opencv2/aruco/charuco.hpp>
#include <random>

#include "synth/scene.h"

namespace semap::synth {
namespace {

using V = Eigen::Vector3f;

class SceneBuilder {
 public:
  SceneBuilder(Scene& scene, uint32_t seed) : scene_(scene), rng_(seed), seed_(seed) {}

  // A material for class `name` of the scene's set.
  uint16_t material(const char* name, V albedo, Pattern pattern, float feature_m,
                    float contrast = 0.45f, std::shared_ptr<const cv::Mat> picture = nullptr) {
    Material m;
    m.picture = std::move(picture);
    m.label = scene_.classes.index(name);
    m.albedo = albedo;
    m.pattern = pattern;
    m.feature_m = feature_m;
    m.contrast = contrast;
    m.seed = seed_ * 131u + static_cast<uint32_t>(scene_.materials.size()) * 977u;
    return scene_.addMaterial(m);
  }

  float jitter(float amplitude) {
    return std::uniform_real_distribution<float>(-amplitude, amplitude)(rng_);
  }

  void box(V center, V half, uint16_t material, float yaw = 0) {
    scene_.addBox(center, half, material, yaw);
  }
  // A box driving, walking or riding at `velocity` (m/s).
  void mover(V center, V half, uint16_t material, V velocity) {
    scene_.addBox(center, half, material);
    scene_.boxes.back().velocity = velocity;
  }
  // A car, body and cabin, at `center` (the body's) moving at `velocity`.
  void car(V center, uint16_t material, V velocity, float half_width = 0.9f) {
    mover(center, V(half_width, 2.1f, 0.55f), material, velocity);
    mover(center + V(0, -0.2f, 0.75f), V(half_width - 0.1f, 1.1f, 0.3f), material, velocity);
  }

 private:
  Scene& scene_;
  std::mt19937 rng_;
  uint32_t seed_;
};

}  // namespace

Scene indoorRoom(uint32_t seed) {
  Scene scene;
  scene.name = "indoor";
  scene.classes = *builtinClassSet("nyu13");
  SceneBuilder b(scene, seed);
  const uint16_t wall = b.material("wall", {0.78f, 0.74f, 0.68f}, Pattern::Tiles, 0.9f, 0.35f);
  const uint16_t floor = b.material("floor", {0.55f, 0.38f, 0.22f}, Pattern::Planks, 1.2f);
  const uint16_t ceiling = b.material("ceiling", {0.9f, 0.9f, 0.88f}, Pattern::Noise, 0.8f, 0.3f);
  const uint16_t window = b.material("window", {0.55f, 0.75f, 0.9f}, Pattern::Tiles, 0.5f, 0.5f);
  const uint16_t painting =
      b.material("painting", {0.7f, 0.4f, 0.25f}, Pattern::Speckle, 0.3f, 0.6f);
  const uint16_t tv = b.material("tv", {0.12f, 0.12f, 0.15f}, Pattern::Noise, 0.3f, 0.6f);
  const uint16_t table = b.material("table", {0.6f, 0.45f, 0.3f}, Pattern::Planks, 0.8f);
  const uint16_t chair = b.material("chair", {0.25f, 0.35f, 0.6f}, Pattern::Stripes, 0.25f);
  const uint16_t sofa = b.material("sofa", {0.6f, 0.2f, 0.2f}, Pattern::Speckle, 0.4f, 0.4f);
  const uint16_t bed = b.material("bed", {0.85f, 0.82f, 0.7f}, Pattern::Stripes, 0.5f, 0.35f);
  const uint16_t books = b.material("books", {0.5f, 0.3f, 0.6f}, Pattern::Stripes, 0.08f, 0.6f);
  const uint16_t furniture = b.material("furniture", {0.45f, 0.3f, 0.18f}, Pattern::Planks, 0.6f);
  const uint16_t objects = b.material("objects", {0.3f, 0.6f, 0.4f}, Pattern::Speckle, 0.15f, 0.6f);

  // The room: 7 x 6 x 2.8 m, seen from inside; walls, floor and ceiling differ per face.
  Box room;
  room.center = V(0, 0, 1.4f);
  room.half_size = V(3.5f, 3.0f, 1.4f);
  room.face_material = {wall, wall, wall, wall, floor, ceiling};
  room.inward = true;
  scene.addBox(room);

  // On the walls: two windows, paintings, a TV above a cabinet.
  b.box(V(1.2f + b.jitter(0.3f), 2.98f, 1.5f), V(0.7f, 0.02f, 0.6f), window);
  b.box(V(-3.48f, -0.8f + b.jitter(0.3f), 1.5f), V(0.02f, 0.6f, 0.55f), window);
  b.box(V(-1.5f, 2.98f, 1.6f), V(0.45f, 0.02f, 0.35f), painting);
  b.box(V(3.48f, 1.2f, 1.6f), V(0.02f, 0.5f, 0.4f), painting);
  b.box(V(0.5f, -2.97f, 1.3f), V(0.55f, 0.03f, 0.33f), tv);
  b.box(V(0.5f, -2.75f, 0.35f), V(0.9f, 0.25f, 0.35f), furniture);
  b.box(V(3.2f, -1.8f, 0.9f), V(0.28f, 0.6f, 0.9f), furniture);  // a wardrobe

  // A table with legs, books and objects on it, chairs around it.
  const V t(0.3f + b.jitter(0.3f), 0.4f + b.jitter(0.3f), 0.0f);
  b.box(t + V(0, 0, 0.74f), V(0.8f, 0.5f, 0.03f), table);
  for (float sx : {-0.72f, 0.72f})
    for (float sy : {-0.42f, 0.42f}) b.box(t + V(sx, sy, 0.355f), V(0.035f, 0.035f, 0.355f), table);
  b.box(t + V(-0.3f, 0.1f, 0.82f), V(0.12f, 0.09f, 0.05f), books, 0.3f);
  b.box(t + V(0.35f, -0.15f, 0.84f), V(0.06f, 0.06f, 0.07f), objects);
  b.box(t + V(0.1f, 0.25f, 0.81f), V(0.1f, 0.05f, 0.04f), objects, 0.7f);
  for (float side : {-1.0f, 1.0f}) {
    const V c = t + V(side * 1.15f, b.jitter(0.1f), 0);
    b.box(c + V(0, 0, 0.45f), V(0.22f, 0.22f, 0.03f), chair);           // seat
    b.box(c + V(side * 0.2f, 0, 0.75f), V(0.03f, 0.22f, 0.3f), chair);  // back
    b.box(c + V(0, 0, 0.21f), V(0.18f, 0.18f, 0.21f), chair);           // base
  }

  // A sofa and a bed along the walls, a bookshelf with books.
  b.box(V(-2.6f, 1.6f + b.jitter(0.2f), 0.25f), V(0.45f, 1.0f, 0.25f), sofa);
  b.box(V(-3.0f, 1.6f, 0.6f), V(0.12f, 1.0f, 0.4f), sofa);
  b.box(V(1.8f + b.jitter(0.2f), -1.4f, 0.27f), V(0.9f, 1.0f, 0.27f), bed);
  b.box(V(-2.2f, -2.8f, 0.9f), V(0.6f, 0.17f, 0.9f), furniture);
  for (int shelf = 0; shelf < 3; ++shelf)
    b.box(V(-2.2f, -2.72f, 0.35f + 0.55f * shelf), V(0.52f, 0.1f, 0.15f), books);
  b.box(V(2.8f, 2.4f, 0.35f), V(0.3f, 0.3f, 0.35f), objects, 0.4f);  // a crate
  b.box(V(-0.1f, -2.75f, 0.84f), V(0.15f, 0.1f, 0.14f), objects);    // a vase on the cabinet
  b.box(V(-1.4f, 1.9f, 0.2f), V(0.25f, 0.2f, 0.2f), objects, 0.3f);  // a box by the sofa
  return scene;
}

Scene outdoorStreet(uint32_t seed, bool traffic) {
  Scene scene;
  scene.name = "outdoor";
  scene.classes = *builtinClassSet("camvid11");
  scene.sky_label = scene.classes.index("sky");
  scene.light_direction = V(0.4f, 0.2f, 1.0f).normalized();
  scene.ambient = 0.5f;
  SceneBuilder b(scene, seed);
  const uint16_t road = b.material("road", {0.35f, 0.35f, 0.37f}, Pattern::Noise, 1.5f, 0.5f);
  const uint16_t pavement =
      b.material("pavement", {0.62f, 0.6f, 0.56f}, Pattern::Tiles, 0.9f, 0.4f);
  const uint16_t building_a =
      b.material("building", {0.7f, 0.55f, 0.45f}, Pattern::Tiles, 2.5f, 0.45f);
  const uint16_t building_b =
      b.material("building", {0.55f, 0.58f, 0.62f}, Pattern::Tiles, 3.0f, 0.45f);
  const uint16_t pole = b.material("pole", {0.4f, 0.4f, 0.42f}, Pattern::Stripes, 0.4f, 0.3f);
  const uint16_t sign = b.material("sign", {0.85f, 0.75f, 0.2f}, Pattern::Stripes, 0.3f, 0.5f);
  const uint16_t trunk = b.material("tree", {0.35f, 0.25f, 0.15f}, Pattern::Stripes, 0.3f, 0.4f);
  const uint16_t foliage = b.material("tree", {0.25f, 0.5f, 0.2f}, Pattern::Speckle, 0.8f, 0.6f);
  const uint16_t fence = b.material("fence", {0.55f, 0.45f, 0.35f}, Pattern::Stripes, 0.5f, 0.6f);
  const uint16_t car_a = b.material("car", {0.7f, 0.1f, 0.1f}, Pattern::Noise, 0.6f, 0.4f);
  const uint16_t car_b = b.material("car", {0.15f, 0.25f, 0.6f}, Pattern::Noise, 0.6f, 0.4f);
  const uint16_t person =
      b.material("pedestrian", {0.3f, 0.25f, 0.4f}, Pattern::Stripes, 0.3f, 0.5f);
  const uint16_t cyclist =
      b.material("bicyclist", {0.2f, 0.55f, 0.3f}, Pattern::Stripes, 0.3f, 0.5f);

  // A street along +y: road 7 m wide, pavements 3 m each side, 120 m long.
  const float length = 120.f;
  b.box(V(0, length / 2 - 10, -0.05f), V(3.5f, length / 2, 0.05f), road);
  for (float side : {-1.f, 1.f}) {
    b.box(V(side * 5.0f, length / 2 - 10, 0.0f), V(1.5f, length / 2, 0.1f), pavement);
    // Buildings: a row of blocks of varying height behind each pavement.
    for (float y = -10; y < length - 10; y += 12.f) {
      const float height = 8.f + 6.f * (0.5f + 0.5f * b.jitter(1.f));
      const uint16_t facade =
          (static_cast<int>(y / 12.f) + (side > 0)) % 2 ? building_a : building_b;
      b.box(V(side * 10.5f, y + 6.f, height / 2), V(4.0f, 5.8f, height / 2), facade);
    }
    // Poles with signs, trees, a fence stretch, at intervals along the kerb.
    for (float y = 0; y < length - 20; y += 15.f) {
      const V base(side * 3.9f, y + b.jitter(2.f), 0);
      b.box(base + V(0, 0, 1.6f), V(0.06f, 0.06f, 1.6f), pole);
      b.box(base + V(0, 0, 2.8f), V(0.03f, 0.35f, 0.3f), sign);
      const V tree = base + V(side * 0.9f, 6.f, 0);
      b.box(tree + V(0, 0, 1.4f), V(0.18f, 0.18f, 1.4f), trunk);
      b.box(tree + V(0, 0, 3.6f), V(1.2f, 1.2f, 1.0f), foliage, 0.5f);
    }
    b.box(V(side * 6.4f, 30.f, 0.6f), V(0.04f, 8.f, 0.5f), fence);
  }
  // Parked cars, people standing on the pavements, a cyclist waiting at the road's edge.
  for (int i = 0; i < 6; ++i) {
    const float side = i % 2 ? 1.f : -1.f;
    const V c(side * 2.3f, 8.f + 14.f * i + b.jitter(2.f), 0.75f);
    b.box(c, V(0.9f, 2.1f, 0.55f), i % 3 ? car_a : car_b, b.jitter(0.05f));
    b.box(c + V(0, -0.2f, 0.75f), V(0.8f, 1.1f, 0.3f), i % 3 ? car_a : car_b);
  }
  for (int i = 0; i < 8; ++i) {
    const float side = i % 2 ? 1.f : -1.f;
    b.box(V(side * (4.6f + b.jitter(0.6f)), 5.f + 11.f * i + b.jitter(3.f), 0.95f),
          V(0.22f, 0.18f, 0.85f), person, b.jitter(1.5f));
  }
  b.box(V(2.9f, 12.f, 0.9f), V(0.3f, 0.9f, 0.85f), cyclist);
  b.box(V(-2.9f, 60.f, 0.9f), V(0.25f, 0.85f, 0.8f), cyclist);
  if (!traffic) return scene;

  // Traffic, added after the static scene so that the rest stays as it is: a car ahead in the
  // lane pulling away, one coming the other way, people walking along the pavements and one
  // crossing the road, a cyclist overtaking at the kerb. Speeds vary a little with the seed.
  b.car(V(-0.5f, 7.f + b.jitter(1.f), 0.75f), car_b, V(0, 5.f + b.jitter(0.5f), 0), 0.8f);
  b.car(V(0.85f, 48.f + b.jitter(2.f), 0.75f), car_a, V(0, -6.f + b.jitter(0.5f), 0), 0.7f);
  for (int i = 0; i < 4; ++i) {
    const float side = i % 2 ? 1.f : -1.f;
    const float direction = i < 2 ? 1.f : -1.f;
    b.mover(V(side * (4.4f + b.jitter(0.3f)), 4.f + 9.f * i + b.jitter(1.f), 0.9f),
            V(0.2f, 0.2f, 0.85f), person, V(0, direction * (1.3f + b.jitter(0.2f)), 0));
  }
  b.mover(V(3.5f, 24.f + b.jitter(1.f), 0.9f), V(0.2f, 0.2f, 0.85f), person,
          V(-(1.3f + b.jitter(0.2f)), 0, 0));
  b.mover(V(2.9f, -1.f, 0.9f), V(0.25f, 0.85f, 0.8f), cyclist, V(0, 4.5f + b.jitter(0.3f), 0));
  return scene;
}

namespace {

// A printed board in a room: its squares' material on white card with the margin a corner
// detector needs, kBoardColumns x kBoardRows squares of kBoardSquareM at the origin facing -y.
Scene boardInRoom(const std::string& name, uint32_t seed,
                  const std::function<uint16_t(SceneBuilder&)>& print) {
  Scene scene;
  scene.name = name;
  scene.classes = *builtinClassSet("nyu13");
  SceneBuilder b(scene, seed);
  const uint16_t wall = b.material("wall", {0.7f, 0.68f, 0.62f}, Pattern::Tiles, 0.9f, 0.35f);
  const uint16_t floor = b.material("floor", {0.55f, 0.38f, 0.22f}, Pattern::Planks, 1.2f);
  const uint16_t white = b.material("painting", {0.92f, 0.92f, 0.92f}, Pattern::Noise, 1.0f, 0.0f);
  const uint16_t squares = print(b);

  // A room round the board, for a background like a real one's.
  Box room;
  room.center = V(0, 1.0f, 0.3f);
  room.half_size = V(2.5f, 2.5f, 1.5f);
  room.face_material = {wall, wall, wall, wall, floor, wall};
  room.inward = true;
  scene.addBox(room);
  // The board's face is the box's -y side, where u runs along z and v along x from the
  // origin, so the squares line up with the face's edges.
  const V squares_half(kBoardColumns * kBoardSquareM / 2, 0.001f, kBoardRows * kBoardSquareM / 2);
  scene.addBox(V(0, 0, 0), squares_half, squares);
  scene.addBox(V(0, 0.008f, 0), squares_half + V(2.5f, 0, 2.5f) * kBoardSquareM + V(0, 0.004f, 0),
               white);
  return scene;
}

}  // namespace

Scene calibrationBoard(uint32_t seed) {
  return boardInRoom("board", seed, [](SceneBuilder& b) {
    return b.material("painting", {0.5f, 0.5f, 0.5f}, Pattern::Checker, kBoardSquareM, 0.9f);
  });
}

Scene charucoBoard(uint32_t seed) {
  return boardInRoom("charuco", seed, [](SceneBuilder& b) {
    constexpr int kPixelsPerSquare = 40;
    const cv::Ptr<cv::aruco::CharucoBoard> board =
        cv::aruco::CharucoBoard::create(kBoardColumns, kBoardRows, kBoardSquareM, kCharucoMarkerM,
                                        cv::aruco::getPredefinedDictionary(kCharucoDictionary));
    auto picture = std::make_shared<cv::Mat>();
    board->draw(cv::Size(kBoardColumns, kBoardRows) * kPixelsPerSquare, *picture, 0, 1);
    return b.material("painting", {0.5f, 0.5f, 0.5f}, Pattern::Picture,
                      kBoardSquareM / static_cast<float>(kPixelsPerSquare), 0.9f,
                      std::move(picture));
  });
}

}  // namespace semap::synth

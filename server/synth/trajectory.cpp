#include "synth/trajectory.h"

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace semap::synth {
namespace {

using Eigen::Vector3d;
constexpr double kTwoPi = 2 * std::numbers::pi;

// Where the camera wanders and what it looks at, per scene.
struct Stage {
  Vector3d centre;       // middle of the camera's path
  Vector3d amplitude;    // half range of the path along x, y, z
  double look_distance;  // how far ahead the camera looks
  double look_height;    // height of the point it looks at
  double heading;        // initial viewing direction (yaw, radians from +x)
  double pan;            // half range of the panning, radians
  double turn_rate;      // steady turn on top of the panning, radians per second
};

Stage stageFor(const Scene& scene) {
  if (scene.sky_label)  // outdoor: on the street, looking along it
    return {{0.0, 6.0, 1.6}, {1.0, 2.0, 0.1}, 12.0, 1.8, std::numbers::pi / 2, 0.5, 0.0};
  // Indoors the camera sweeps the room: 0.45 rad/s (under a degree per frame) shows most of
  // it in 10 s, as a person scanning a room would.
  return {{0.3, 0.2, 1.5}, {1.0, 0.7, 0.15}, 2.5, 1.3, -1.0, 0.3, 0.45};
}

// Small smooth hand tremor: a few incommensurate sines per axis with seeded phases.
class Tremor {
 public:
  explicit Tremor(uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> phase(0, kTwoPi);
    for (auto& p : phases_) p = phase(rng);
  }
  Vector3d at(double t_s, double amplitude) const {
    Vector3d v;
    for (int a = 0; a < 3; ++a)
      v[a] = amplitude * (0.6 * std::sin(kTwoPi * 1.3 * t_s + phases_[3 * a]) +
                          0.3 * std::sin(kTwoPi * 2.9 * t_s + phases_[3 * a + 1]) +
                          0.1 * std::sin(kTwoPi * 6.1 * t_s + phases_[3 * a + 2]));
    return v;
  }

 private:
  double phases_[9];
};

SE3 handheldPose(const Stage& s, const Tremor& tremor, double t_position, double t_view) {
  const Vector3d eye = s.centre +
                       Vector3d(s.amplitude.x() * std::sin(kTwoPi * 0.05 * t_position),
                                s.amplitude.y() * std::sin(kTwoPi * 0.075 * t_position + 1.0),
                                s.amplitude.z() * std::sin(kTwoPi * 0.1 * t_position)) +
                       tremor.at(t_position, 0.004);  // 4 mm of hand jitter
  const double yaw = s.heading + s.turn_rate * t_view + s.pan * std::sin(kTwoPi * 0.04 * t_view);
  const Vector3d target(eye.x() + s.look_distance * std::cos(yaw),
                        eye.y() + s.look_distance * std::sin(yaw),
                        s.look_height + 0.6 * std::sin(kTwoPi * 0.06 * t_view));
  return lookAt(eye, target + tremor.at(t_view + 100.0, 0.01));
}

// Once round the middle of the room looking in at it, as in TUM's fr3/long_office_household
// (a loop round a desk): the furniture in front, the far walls behind it. 1.6 m from the
// middle keeps the camera clear of the furniture; it looks at table height, 0.8 m. The
// tremor fades out at both ends so that the last pose is the first.
SE3 loopPose(const Stage& s, const Tremor& tremor, int i, int frames) {
  const double share = static_cast<double>(i) / std::max(1, frames - 1);
  const double angle = kTwoPi * share;
  const double t = i / kFramesPerSecond;
  const double closed = std::sin(std::numbers::pi * share);
  const double radius = 1.6 + 0.15 * std::sin(3 * angle);
  const Vector3d eye =
      Vector3d(s.centre.x() + radius * std::cos(angle), s.centre.y() + radius * std::sin(angle),
               s.centre.z() + 0.1 * std::sin(2 * angle)) +
      closed * tremor.at(t, 0.004);
  const Vector3d target =
      Vector3d(s.centre.x(), s.centre.y(), 0.8) + closed * tremor.at(t + 100.0, 0.01);
  return lookAt(eye, target);
}

// Waving a camera at the calibration board (the origin, facing -y), as one does to calibrate:
// 0.45-0.75 m away, swinging round it and over and under it, rolling, and aiming off its
// centre so that it crosses the image's edges, where the lens distorts most.
SE3 boardPose(double t) {
  const auto wave = [t](double hz, double phase) { return std::sin(kTwoPi * hz * t + phase); };
  const double azimuth = 0.6 * wave(0.13, 0), elevation = 0.4 * wave(0.19, 1);
  const double distance = 0.6 + 0.15 * wave(0.07, 2), roll = 0.3 * wave(0.11, 3);
  const Vector3d eye =
      distance * Vector3d(std::sin(azimuth) * std::cos(elevation),
                          -std::cos(azimuth) * std::cos(elevation), std::sin(elevation));
  const Vector3d target(0.12 * wave(0.23, 4), 0, 0.09 * wave(0.29, 5));
  const SE3 upright = lookAt(eye, target);
  return upright *
         SE3(Eigen::Quaterniond(Eigen::AngleAxisd(roll, Vector3d::UnitZ())), Vector3d::Zero());
}

}  // namespace

std::vector<std::string> trajectoryNames() {
  return {"handheld", "loop", "outward_loop", "rotation_start", "fast", "driving", "board"};
}

SE3 lookAt(const Vector3d& eye, const Vector3d& target) {
  const Vector3d forward = (target - eye).normalized();
  Vector3d right = forward.cross(Vector3d::UnitZ());
  if (right.norm() < 1e-9) right = Vector3d::UnitX();  // looking straight up or down
  right.normalize();
  const Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_camera;
  world_from_camera << right, down, forward;
  return SE3(Eigen::Quaterniond(world_from_camera), eye);
}

std::vector<SE3> makeTrajectory(const Scene& scene, const std::string& name, int frames,
                                uint32_t seed) {
  if (frames < 1) throw std::invalid_argument("trajectory: frames must be at least 1");
  const Stage stage = stageFor(scene);
  const Tremor tremor(seed);
  std::vector<SE3> poses;
  poses.reserve(frames);
  for (int i = 0; i < frames; ++i) {
    const double t = i / kFramesPerSecond;
    if (name == "handheld") {
      poses.push_back(handheldPose(stage, tremor, t, t));
    } else if (name == "fast") {
      poses.push_back(handheldPose(stage, tremor, 3 * t, 3 * t));
    } else if (name == "rotation_start") {
      const double still_s = 0.2 * frames / kFramesPerSecond;
      poses.push_back(handheldPose(stage, tremor, std::max(0.0, t - still_s), t));
    } else if (name == "outward_loop") {
      // Round a circle looking out at the walls: a hard case for a direct method, as single
      // tiled walls fill the view for seconds.
      const double angle = kTwoPi * i / std::max(1, frames - 1);  // last frame = first frame
      const double radius = std::min(stage.amplitude.x(), stage.amplitude.y()) * 1.2;
      const Vector3d eye =
          stage.centre + Vector3d(radius * std::cos(angle), radius * std::sin(angle), 0);
      const Vector3d outward(std::cos(angle + 0.6), std::sin(angle + 0.6), 0);
      poses.push_back(lookAt(
          eye, eye + stage.look_distance * outward + Vector3d(0, 0, stage.look_height - eye.z())));
    } else if (name == "loop") {
      poses.push_back(loopPose(stage, tremor, i, frames));
    } else if (name == "driving") {
      if (!scene.sky_label)
        throw std::invalid_argument("trajectory 'driving' needs the outdoor scene");
      // 3 m/s in the right-hand lane with a gentle sway; the camera 1.5 m above the road.
      const Vector3d eye(-0.6 + 0.15 * std::sin(kTwoPi * 0.1 * t), -5.0 + 3.0 * t, 1.5);
      const double yaw = std::numbers::pi / 2 + 0.05 * std::sin(kTwoPi * 0.07 * t);
      poses.push_back(lookAt(eye, eye + Vector3d(10 * std::cos(yaw), 10 * std::sin(yaw), -0.3)));
    } else if (name == "board") {
      if (scene.name != "board" && scene.name != "charuco")
        throw std::invalid_argument("trajectory 'board' needs the board or charuco scene");
      poses.push_back(boardPose(t));
    } else {
      throw std::invalid_argument(
          "unknown trajectory '" + name +
          "' (known: handheld, loop, outward_loop, rotation_start, fast, driving, board)");
    }
  }
  return poses;
}

}  // namespace semap::synth

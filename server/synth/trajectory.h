// Camera trajectories for the synthetic sequences, as world_from_camera poses at 30 frames
// per second. Motion is defined in seconds, so a longer sequence goes further rather than
// faster. Camera frame: x right, y down, z forward (OpenCV).
#pragma once

#include <string>
#include <vector>

#include "core/transform.h"
#include "synth/scene.h"

namespace semap::synth {

inline constexpr double kFramesPerSecond = 30.0;

// handheld: smooth walking-pace motion with small hand jitter, panning over the scene.
// loop: once round the middle of the room looking in at it, ending where it started (for
//   loop closure; the whole sequence is one circle, so more frames go slower).
// outward_loop: the same kind of circle looking out at the walls (a hard case: single
//   tiled walls fill the view).
// rotation_start: like handheld, but the first 20 % is pure rotation (no translation).
// fast: handheld at three times the speed.
// driving: forward along the street (outdoor scene only).
// board: waved in front of the calibration board (board scene only).
std::vector<std::string> trajectoryNames();

// Throws std::invalid_argument for an unknown name, frames < 1, or a trajectory that does
// not fit the scene (driving indoors).
std::vector<SE3> makeTrajectory(const Scene& scene, const std::string& name, int frames,
                                uint32_t seed);

// world_from_camera for a camera at `eye` looking at `target`, world z up.
SE3 lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target);

}  // namespace semap::synth

// Procedural surface textures for the synthetic scenes. A direct SLAM method tracks image
// gradients, so every surface carries texture at several scales (fractal value noise from
// centimetres to a metre) on top of a pattern typical of its class (planks, tiles, stripes).
// Textures are functions of surface coordinates in metres: a point looks the same from every
// view, which is what makes the ground truth photometrically consistent.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>

namespace semap::synth {

enum class Pattern : uint8_t {
  Noise,    // fractal noise only
  Planks,   // long boards (floors, tables)
  Tiles,    // a grid of tiles with grout lines (walls, pavements)
  Stripes,  // regular stripes (books, fences)
  Speckle,  // fine high-contrast speckles (objects, foliage)
  Checker,  // squares of feature_m, no noise: a calibration board (aligned to u = v = 0)
  Picture,  // Material::picture, feature_m metres per pixel, no noise (a printed ChArUco board)
};

struct Material {
  uint8_t label = 0;                         // class index in the scene's class set
  Eigen::Vector3f albedo{0.5f, 0.5f, 0.5f};  // linear RGB in [0, 1]
  Pattern pattern = Pattern::Noise;
  float feature_m = 0.5f;  // size of the pattern's largest features, metres
  float contrast = 0.45f;  // how much texture modulates the albedo, 0..1
  uint32_t seed = 0;       // makes two materials with the same settings differ
  // Pattern::Picture: grey levels (CV_8U) centred on u = v = 0, its columns along v and its
  // rows along -u (upright on a face whose u axis points up); white outside it.
  std::shared_ptr<const cv::Mat> picture;
};

// Value noise in [0, 1] at (u, v), lattice spacing 1, deterministic in `seed`.
float valueNoise(float u, float v, uint32_t seed);
// Sum of `octaves` noise layers, each at twice the frequency and half the weight; in [0, 1].
float fractalNoise(float u, float v, uint32_t seed, int octaves);

// The material's colour at surface coordinates (u, v) in metres, linear RGB in [0, 1].
Eigen::Vector3f shadeMaterial(const Material& material, float u, float v);

}  // namespace semap::synth

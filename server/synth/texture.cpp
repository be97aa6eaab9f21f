#include "synth/texture.h"

#include <algorithm>
#include <cmath>

namespace semap::synth {
namespace {

// A 32-bit integer hash (Wang/Jenkins style mixing); good enough to decorrelate lattice
// points, and identical on every platform.
uint32_t hash(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = static_cast<uint32_t>(x) * 0x8da6b343u ^ static_cast<uint32_t>(y) * 0xd8163841u ^
               seed * 0xcb1ab31fu;
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}

float lattice(int32_t x, int32_t y, uint32_t seed) {
  return static_cast<float>(hash(x, y, seed) >> 8) * (1.0f / 16777216.0f);
}

float smooth(float t) { return t * t * (3.0f - 2.0f * t); }

// The picture's grey level at (u, v), bilinear, white outside it.
float pictureAt(const cv::Mat& picture, float metres_per_pixel, float u, float v) {
  const float column = v / metres_per_pixel + 0.5f * static_cast<float>(picture.cols) - 0.5f;
  const float row = -u / metres_per_pixel + 0.5f * static_cast<float>(picture.rows) - 0.5f;
  const float c0 = std::floor(column), r0 = std::floor(row);
  const float tc = column - c0, tr = row - r0;
  auto at = [&](float r, float c) {
    if (r < 0 || c < 0 || r >= static_cast<float>(picture.rows) ||
        c >= static_cast<float>(picture.cols))
      return 1.0f;
    return picture.at<uint8_t>(static_cast<int>(r), static_cast<int>(c)) / 255.0f;
  };
  const float top = at(r0, c0) + (at(r0, c0 + 1) - at(r0, c0)) * tc;
  const float bottom = at(r0 + 1, c0) + (at(r0 + 1, c0 + 1) - at(r0 + 1, c0)) * tc;
  return top + (bottom - top) * tr;
}

// Octaves of detail below the pattern's largest feature: from feature_m down to feature_m/32.
constexpr int kOctaves = 6;

}  // namespace

float valueNoise(float u, float v, uint32_t seed) {
  const float fu = std::floor(u), fv = std::floor(v);
  const auto iu = static_cast<int32_t>(fu), iv = static_cast<int32_t>(fv);
  const float tu = smooth(u - fu), tv = smooth(v - fv);
  const float a = lattice(iu, iv, seed), b = lattice(iu + 1, iv, seed);
  const float c = lattice(iu, iv + 1, seed), d = lattice(iu + 1, iv + 1, seed);
  return (a + (b - a) * tu) + ((c + (d - c) * tu) - (a + (b - a) * tu)) * tv;
}

float fractalNoise(float u, float v, uint32_t seed, int octaves) {
  float sum = 0, weight = 0.5f, total = 0, frequency = 1;
  for (int o = 0; o < octaves; ++o) {
    sum += weight * valueNoise(u * frequency, v * frequency, seed + 7919u * o);
    total += weight;
    weight *= 0.5f;
    frequency *= 2.0f;
  }
  return sum / total;
}

Eigen::Vector3f shadeMaterial(const Material& m, float u, float v) {
  const float su = u / m.feature_m, sv = v / m.feature_m;
  const float noise = fractalNoise(su * 2.0f, sv * 2.0f, m.seed, kOctaves);
  float pattern = 0.5f;
  switch (m.pattern) {
    case Pattern::Noise:
      pattern = noise;
      break;
    case Pattern::Planks: {
      // Boards a fifth of the feature wide, each with its own shade and long grain.
      const float board = std::floor(sv * 5.0f);
      const float shade = lattice(static_cast<int32_t>(board), 0, m.seed);
      const float grain = fractalNoise(su * 0.5f, sv * 40.0f, m.seed + 1, 4);
      const float seam = std::abs(sv * 5.0f - board - 0.5f) > 0.46f ? 0.25f : 1.0f;
      pattern = seam * (0.35f + 0.35f * shade + 0.3f * grain);
      break;
    }
    case Pattern::Tiles: {
      const float tu = su * 3.0f - std::floor(su * 3.0f), tv = sv * 3.0f - std::floor(sv * 3.0f);
      const bool grout = tu < 0.06f || tv < 0.06f;
      const float shade = lattice(static_cast<int32_t>(std::floor(su * 3.0f)),
                                  static_cast<int32_t>(std::floor(sv * 3.0f)), m.seed);
      pattern = grout ? 0.15f : 0.45f + 0.25f * shade + 0.3f * noise;
      break;
    }
    case Pattern::Stripes: {
      const float s = 0.5f + 0.5f * std::sin(su * 12.566f + 3.0f * noise);
      pattern = 0.3f + 0.4f * s + 0.3f * noise;
      break;
    }
    case Pattern::Speckle: {
      const float fine = valueNoise(su * 24.0f, sv * 24.0f, m.seed + 3);
      pattern = 0.4f * noise + 0.6f * (fine > 0.6f ? 1.0f : 0.2f);
      break;
    }
    case Pattern::Checker:
      pattern = (static_cast<int64_t>(std::floor(su)) + static_cast<int64_t>(std::floor(sv))) % 2
                    ? 1.0f
                    : 0.0f;
      break;
    case Pattern::Picture:
      pattern = m.picture ? pictureAt(*m.picture, m.feature_m, u, v) : 0.5f;
      break;
  }
  const float modulation =
      (1.0f - m.contrast) + m.contrast * 2.0f * std::clamp(pattern, 0.0f, 1.0f);
  return (m.albedo * modulation).cwiseMin(1.0f).cwiseMax(0.0f);
}

}  // namespace semap::synth

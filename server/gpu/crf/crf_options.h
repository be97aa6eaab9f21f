// Options of the 3-D dense CRF (DESIGN.md §7; paper eqs. 4-8). Kernel 1 (smoothness) on
// position + normal with Potts compatibility; kernel 2 (semantic) on position + fused class
// probabilities with a symmetric M x M compatibility. Spatial bandwidths are in map units;
// left at 0 they default to a fraction of the map's reference scale (its median scene
// depth: a monocular map has no metric scale). JSON keys are the field names.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace semap::gpu::crf {

enum class Normalization {
  None,       // exactly the paper's sum over j != i
  Symmetric,  // k(i, j) / sqrt(d_i d_j), d_i = sum_j k(i, j)
  After,      // each filtered sum divided by sum_j k(i, j)
};

struct CrfOptions {
  int iterations = 5;    // mean-field updates (densecrf's default)
  double w1 = 1.0;       // weight of the smoothness kernel
  double theta_pn = 0;   // its spatial bandwidth, map units (0: 0.02 x reference scale)
  double theta_n = 0.3;  // its normal bandwidth (difference of unit normals)
  double w2 = 1.0;       // weight of the semantic kernel
  double theta_ps = 0;   // its spatial bandwidth, map units (0: 0.08 x reference scale)
  double theta_s = 0.3;  // its bandwidth on class-probability vectors
  std::vector<std::vector<double>> compat;  // M x M for kernel 2; empty = Potts
  double radius_sigmas = 3;                 // neighbours within this many theta_p; 0 = every point
  int max_neighbors = 32;                   // keep the strongest K per point and kernel; 0 = all
  Normalization normalization = Normalization::None;

  // Throws std::invalid_argument naming the field; `classes` checks compat's size.
  void validate(int classes) const;
  // Bandwidths made absolute for a map whose reference scale (median depth) is `scale`.
  CrfOptions resolved(double scale) const;

  nlohmann::json toJson() const;
  // Missing keys keep their defaults; an unknown key is an error.
  static CrfOptions fromJson(const nlohmann::json& json);
};

}  // namespace semap::gpu::crf

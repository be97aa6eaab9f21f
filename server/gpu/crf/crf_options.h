// Options of the 3-D dense CRF (docs/architecture.md §7; paper eqs. 4-8). Kernel 1 (smoothness) on
// position + normal with Potts compatibility; kernel 2 (semantic) on position + fused class
// probabilities with a symmetric M x M compatibility. Spatial bandwidths are in map units;
// left at 0 they default to a fraction of the map's reference scale (its median scene
// depth: a monocular map has no metric scale). JSON keys are the field names.
//
// The defaults: symmetric normalisation, each kernel cut at one bandwidth, w1 = 1, w2 = 4.
// On the densecrf anchor's room clouds (../shared/anchors/densecrf, its kernel weights and
// bandwidths, 59.5 % right before) the exact mean field within 1-1.5 bandwidths is more
// accurate than within 2.5 (97.2 % against 97.0 % at 100 k points), and symmetric
// normalisation more than mean (97.2 % against 94.8 %); within one bandwidth 32 stratified
// samples are nearly exact (97.0 % at 100 k, 97.7 % at 400 k), where within three they lose
// 1.5 points to sampling noise (95.4 %). densecrf's own default gives 96.5 % and 97.1 %. On
// semap maps of five synthetic sequences (two rooms, three streets, one with traffic; 320 x
// 240, 150 frames, simulated CNN at 70 %) these defaults raise the CRF's pixel average by
// 0.5-0.7 points over the previous ones (mean normalisation, three bandwidths, w1 = 2) and its
// class average by 0.1-0.8 on four of them, 0.7 lower on one room; on CamVid seq15hz they are
// within 0.2 points. A stronger smoothness kernel (w1 = 2) costs small classes: 1.5 points of
// class average on a room. docs/notes/fusion-and-crf.md has the earlier measurements.
#pragma once

#include <array>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

namespace semap::gpu::crf {

// How max_neighbours picks the neighbours it keeps.
enum class NeighbourSampling {
  Strongest,   // the K largest kernel values (densecrf-style truncation); on a dense cloud
               // these are the nearest few centimetres, so large kernels lose their reach
  Stratified,  // K candidates spread evenly in candidate order (gpu/crf/cell_grid.h), those
               // within the radius kept with weights scaled by candidates / K: an unbiased
               // estimate of the full sum over the radius at O(K) cost
};

enum class Normalisation {
  None,       // exactly the paper's sum over j != i
  Symmetric,  // k(i, j) / sqrt(d_i d_j), d_i = sum_j k(i, j)
  After,      // each filtered sum divided by sum_j k(i, j)
  Mean,       // every sum divided by the mean over points of sum_j k(i, j): the paper's
              // unnormalised sums, made independent of the map's point density
};

struct CrfOptions {
  int iterations = 5;    // mean-field updates (densecrf's default)
  double w1 = 1.0;       // weight of the smoothness kernel
  double theta_pn = 0;   // its spatial bandwidth, map units (0: 0.07 x reference scale)
  double theta_n = 0.3;  // its normal bandwidth (difference of unit normals)
  double w2 = 4.0;       // weight of the semantic kernel
  double theta_ps = 0;   // its spatial bandwidth, map units (0: 0.10 x reference scale)
  double theta_s = 0.3;  // its bandwidth on class-probability vectors
  std::vector<std::vector<double>> compat;  // M x M for kernel 2; empty = Potts
  double radius_sigmas = 1;                 // neighbours within this many theta_p; 0 = every point
  // K per point and kernel (see neighbour_sampling); 0 = all. On the 400 k-point room cloud
  // ("after", w = 5, three bandwidths) 32 keeps 96.7 % right against 96.9 % for 64, at half
  // the graph and iteration time.
  int max_neighbours = 32;
  NeighbourSampling neighbour_sampling = NeighbourSampling::Stratified;
  Normalisation normalisation = Normalisation::Symmetric;

  // Throws std::invalid_argument naming the field; `classes` checks compat's size.
  void validate(int classes) const;
  // Bandwidths made absolute for a map whose reference scale (median depth) is `scale`.
  CrfOptions resolved(double scale) const;

  nlohmann::json toJson() const;
  // Missing keys keep their defaults; an unknown key is an error.
  static CrfOptions fromJson(const nlohmann::json& json);

  static constexpr std::array<std::pair<NeighbourSampling, const char*>, 2> kSamplingNames{
      {{NeighbourSampling::Strongest, "strongest"}, {NeighbourSampling::Stratified, "stratified"}}};
  static constexpr std::array<std::pair<Normalisation, const char*>, 4> kNormalisationNames{
      {{Normalisation::None, "none"},
       {Normalisation::Symmetric, "symmetric"},
       {Normalisation::After, "after"},
       {Normalisation::Mean, "mean"}}};
  // The keys as they were spelt before the code took one spelling: files written by hand
  // (and the anchors' scripts) keep working.
  static constexpr std::array<std::pair<const char*, const char*>, 3> kJsonAliases{
      {{"max_neighbors", "max_neighbours"},
       {"neighbor_sampling", "neighbour_sampling"},
       {"normalization", "normalisation"}}};
  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("iterations", self.iterations);
    visit("w1", self.w1);
    visit("theta_pn", self.theta_pn);
    visit("theta_n", self.theta_n);
    visit("w2", self.w2);
    visit("theta_ps", self.theta_ps);
    visit("theta_s", self.theta_s);
    visit("compat", self.compat);
    visit("radius_sigmas", self.radius_sigmas);
    visit("max_neighbours", self.max_neighbours);
    visit("neighbour_sampling", self.neighbour_sampling, kSamplingNames);
    visit("normalisation", self.normalisation, kNormalisationNames);
  }
  // The same from a JSON file; throws std::runtime_error naming the file and the problem.
  static CrfOptions fromFile(const std::string& file);
};

}  // namespace semap::gpu::crf

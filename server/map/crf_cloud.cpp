#include "map/crf_cloud.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/huge_pages.h"

namespace semap::map {

// Rows of probabilities must sum to 1 within this (8-bit quantised inputs are off by ~M/255).
constexpr double kRowSumTolerance = 0.05;

gpu::crf::CrfInput crfInputFromPly(const PlyTable& t, const std::string& file) {
  auto need = [&](const std::string& name) {
    const auto c = t.column(name);
    if (!c) throw std::runtime_error(file + ": no property '" + name + "'");
    return *c;
  };
  const size_t x = need("x"), y = need("y"), z = need("z");
  const auto nx = t.column("nx"), ny = t.column("ny"), nz = t.column("nz");
  const bool normals = nx && ny && nz;
  if (!normals && (nx || ny || nz))
    throw std::runtime_error(file + ": nx, ny, nz must come together");
  std::vector<size_t> prob;
  while (const auto c = t.column("prob_" + std::to_string(prob.size()))) prob.push_back(*c);
  if (prob.size() < 2) throw std::runtime_error(file + ": needs prob_0 .. prob_{M-1} with M >= 2");
  if (prob.size() > 64)
    throw std::runtime_error(file + ": " + std::to_string(prob.size()) + " classes; at most 64");
  if (t.rows() == 0) throw std::runtime_error(file + ": no points");
  // The CRF sees only differences of positions, in float: positions relative to the
  // centroid keep a georeferenced cloud (UTM coordinates in the millions) precise, and
  // within the cell grid's range.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (size_t r = 0; r < t.rows(); ++r) {
    const Eigen::Vector3d p(t.at(r, x), t.at(r, y), t.at(r, z));
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > std::numeric_limits<float>::max())
      throw std::runtime_error(file + ": point " + std::to_string(r) +
                               " has a coordinate that is NaN, infinite or beyond float range");
    centroid += p / static_cast<double>(t.rows());
  }
  gpu::crf::CrfInput in;
  in.classes = static_cast<int>(prob.size());
  reserveInHugePages(in.position, t.rows());
  reserveInHugePages(in.normal, t.rows());
  reserveInHugePages(in.probability, t.rows() * prob.size());
  for (size_t r = 0; r < t.rows(); ++r) {
    const Eigen::Vector3d p(t.at(r, x), t.at(r, y), t.at(r, z));
    in.position.push_back((p - centroid).cast<float>());
    Eigen::Vector3f n = Eigen::Vector3f::Zero();
    if (normals) {
      const Eigen::Vector3d n_in(t.at(r, *nx), t.at(r, *ny), t.at(r, *nz));
      if (!n_in.allFinite())
        throw std::runtime_error(file + ": point " + std::to_string(r) +
                                 " has a NaN or infinite normal");
      n = n_in.normalized().cast<float>();  // Eigen leaves a zero normal zero
    }
    in.normal.push_back(n);
    double sum = 0;
    for (size_t c : prob) {
      const double v = t.at(r, c);
      if (!std::isfinite(v) || v < 0 || v > 1)
        throw std::runtime_error(file + ": point " + std::to_string(r) +
                                 " has a probability outside [0, 1]");
      sum += v;
    }
    if (std::abs(sum - 1) > kRowSumTolerance)
      throw std::runtime_error(file + ": probabilities of point " + std::to_string(r) + " sum to " +
                               std::to_string(sum));
    for (size_t c : prob) in.probability.push_back(static_cast<float>(t.at(r, c) / sum));
  }
  return in;
}

double referenceScale(const gpu::crf::CrfInput& in) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : in.position) centroid += p.cast<double>();
  centroid /= static_cast<double>(in.size());
  std::vector<double> d;
  for (const auto& p : in.position) d.push_back((p.cast<double>() - centroid).norm());
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return std::max(d[d.size() / 2], 1e-9);
}

}  // namespace semap::map

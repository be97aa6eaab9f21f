#include "map/crf_cloud.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>

#include "core/huge_pages.h"
#include "core/parallel.h"

namespace semap::map {

// Rows of probabilities must sum to 1 within this (8-bit quantised inputs are off by ~M/255).
constexpr double kRowSumTolerance = 0.05;

namespace {

// Row r of the table into row r of `in`; what is wrong with it, or "".
template <typename Table>
std::string convertRow(const Table& t, size_t r, const std::array<size_t, 3>& xyz,
                       const std::optional<std::array<size_t, 3>>& normals,
                       const std::vector<size_t>& prob, const Eigen::Vector3d& centroid,
                       gpu::crf::CrfInput& in) {
  const Eigen::Vector3d p(t.at(r, xyz[0]), t.at(r, xyz[1]), t.at(r, xyz[2]));
  in.position[r] = (p - centroid).cast<float>();
  Eigen::Vector3f n = Eigen::Vector3f::Zero();
  if (normals) {
    const Eigen::Vector3d n_in(t.at(r, (*normals)[0]), t.at(r, (*normals)[1]),
                               t.at(r, (*normals)[2]));
    if (!n_in.allFinite()) return "point " + std::to_string(r) + " has a NaN or infinite normal";
    n = n_in.normalized().cast<float>();  // Eigen leaves a zero normal zero
  }
  in.normal[r] = n;
  double sum = 0;
  for (size_t c : prob) {
    const double v = t.at(r, c);
    if (!std::isfinite(v) || v < 0 || v > 1)
      return "point " + std::to_string(r) + " has a probability outside [0, 1]";
    sum += v;
  }
  if (std::abs(sum - 1) > kRowSumTolerance)
    return "probabilities of point " + std::to_string(r) + " sum to " + std::to_string(sum);
  float* out = &in.probability[r * prob.size()];
  for (size_t c = 0; c < prob.size(); ++c) out[c] = static_cast<float>(t.at(r, prob[c]) / sum);
  return "";
}

// The input from a PlyTable or a MappedPly (rows(), column(), at()).
template <typename Table>
gpu::crf::CrfInput inputFromTable(const Table& t, const std::string& file) {
  auto need = [&](const std::string& name) {
    const auto c = t.column(name);
    if (!c) throw std::runtime_error(file + ": no property '" + name + "'");
    return *c;
  };
  const size_t x = need("x"), y = need("y"), z = need("z");
  const auto nx = t.column("nx"), ny = t.column("ny"), nz = t.column("nz");
  const bool with_normals = nx && ny && nz;
  if (!with_normals && (nx || ny || nz))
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
  const size_t m = prob.size();
  std::optional<std::array<size_t, 3>> normals;
  if (with_normals) normals = std::array<size_t, 3>{*nx, *ny, *nz};
  in.position = vectorInHugePages<Eigen::Vector3f>(t.rows());
  in.normal = vectorInHugePages<Eigen::Vector3f>(t.rows());
  in.probability = vectorInHugePages<float>(t.rows() * m);
  // Rows on all cores; of the rows that are wrong, the first is the one reported.
  std::mutex error_mutex;
  size_t first_bad = t.rows();
  std::string error;
  parallelFor(t.rows(), [&](size_t begin, size_t end) {
    for (size_t r = begin; r < end; ++r) {
      const std::string problem = convertRow(t, r, {x, y, z}, normals, prob, centroid, in);
      if (problem.empty()) continue;
      std::lock_guard lock(error_mutex);
      if (r < first_bad) first_bad = r, error = problem;
      return;
    }
  });
  if (first_bad < t.rows()) throw std::runtime_error(file + ": " + error);
  return in;
}

}  // namespace

gpu::crf::CrfInput crfInputFromPly(const PlyTable& table, const std::string& file) {
  return inputFromTable(table, file);
}

gpu::crf::CrfInput crfInputFromPly(const MappedPly& ply, const std::string& file) {
  return inputFromTable(ply, file);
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

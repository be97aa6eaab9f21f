#include "map/crf_cloud.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>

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

// The sum of f(i) over [0, n), a block at a time on all cores; the blocks are fixed by n
// alone, so the sum is the same on any number of cores.
template <typename F>
Eigen::Vector3d sumInBlocks(size_t n, F&& f) {
  constexpr size_t kBlocks = 64;
  std::vector<Eigen::Vector3d> sums(kBlocks, Eigen::Vector3d::Zero());
  parallelFor(kBlocks, [&](size_t first, size_t last) {
    for (size_t b = first; b < last; ++b)
      for (size_t i = n * b / kBlocks; i < n * (b + 1) / kBlocks; ++i) sums[b] += f(i);
  });
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& s : sums) sum += s;
  return sum;
}

// The mean of the points' positions; throws for the first point that is not finite in float.
template <typename Table>
Eigen::Vector3d centroidOf(const Table& t, const std::array<size_t, 3>& xyz,
                           const std::string& file) {
  auto point = [&](size_t r) {
    return Eigen::Vector3d(t.at(r, xyz[0]), t.at(r, xyz[1]), t.at(r, xyz[2]));
  };
  auto valid = [](const Eigen::Vector3d& p) {
    return p.allFinite() && p.cwiseAbs().maxCoeff() <= std::numeric_limits<float>::max();
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d sum = sumInBlocks(t.rows(), [&](size_t r) {
    const Eigen::Vector3d p = point(r);
    return valid(p) ? p : Eigen::Vector3d::Constant(nan);
  });
  if (!sum.allFinite()) {  // a bad point, or more: the first is the one named
    for (size_t r = 0; r < t.rows(); ++r)
      if (!valid(point(r)))
        throw std::runtime_error(file + ": point " + std::to_string(r) +
                                 " has a coordinate that is NaN, infinite or beyond float range");
  }
  return sum / static_cast<double>(t.rows());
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
  const Eigen::Vector3d centroid = centroidOf(t, {x, y, z}, file);
  gpu::crf::CrfInput in;
  in.classes = static_cast<int>(prob.size());
  const size_t m = prob.size();
  std::optional<std::array<size_t, 3>> normals;
  if (with_normals) normals = std::array<size_t, 3>{*nx, *ny, *nz};
  in.position = std::vector<Eigen::Vector3f>(t.rows());
  in.normal = std::vector<Eigen::Vector3f>(t.rows());
  in.probability = std::vector<float>(t.rows() * m);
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
  const size_t n = in.size();
  if (n == 0) throw std::invalid_argument("referenceScale: no points");
  const Eigen::Vector3d centroid =
      sumInBlocks(n, [&](size_t i) { return in.position[i].cast<double>().eval(); }) /
      static_cast<double>(n);
  std::vector<double> d(n);
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) d[i] = (in.position[i].cast<double>() - centroid).norm();
  });
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(n / 2), d.end());
  return std::max(d[n / 2], 1e-9);
}

}  // namespace semap::map

// `semap crf IN.ply -o OUT.ply`: the 3-D dense CRF on a labelled point cloud. Input: x y z,
// optional nx ny nz, prob_0 .. prob_{M-1} (rows summing to 1). Output: the same points in the
// same order with every input property, plus label, confidence and q_0 .. q_{M-1}.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "gpu/context.h"
#include "gpu/crf/crf_gpu.h"
#include "gpu/crf/crf_reference.h"
#include "gpu/crf/dense_crf.h"
#include "map/ply.h"

namespace semap::app {
namespace {

struct CrfArgs {
  std::string input, output, options_file, device;
  bool reference = false;
};

// Rows of probabilities must sum to 1 within this (8-bit quantised inputs are off by ~M/255).
constexpr double kRowSumTolerance = 0.05;

gpu::crf::CrfInput readCloud(const map::PlyTable& t, const std::string& file) {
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
  gpu::crf::CrfInput in;
  in.classes = static_cast<int>(prob.size());
  for (size_t r = 0; r < t.rows(); ++r) {
    const Eigen::Vector3d p(t.at(r, x), t.at(r, y), t.at(r, z));
    if (!p.allFinite())
      throw std::runtime_error(file + ": point " + std::to_string(r) +
                               " has a NaN or infinite coordinate");
    in.position.push_back(p.cast<float>());
    Eigen::Vector3f n = Eigen::Vector3f::Zero();
    if (normals) {
      n = Eigen::Vector3f(float(t.at(r, *nx)), float(t.at(r, *ny)), float(t.at(r, *nz)));
      if (!n.allFinite())
        throw std::runtime_error(file + ": point " + std::to_string(r) + " has a NaN normal");
      if (n.norm() > 0) n.normalize();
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

// A PLY has no camera: its reference scale is the median distance of points from their centroid.
double referenceScale(const gpu::crf::CrfInput& in) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : in.position) centroid += p.cast<double>();
  centroid /= static_cast<double>(in.size());
  std::vector<double> d;
  for (const auto& p : in.position) d.push_back((p.cast<double>() - centroid).norm());
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return std::max(d[d.size() / 2], 1e-9);
}

int runCrf(const CrfArgs& a) {
  map::PlyTable table = map::readPly(a.input);
  const gpu::crf::CrfInput in = readCloud(table, a.input);
  gpu::crf::CrfOptions options;
  if (!a.options_file.empty()) options = gpu::crf::CrfOptions::fromFile(a.options_file);
  options.validate(in.classes);
  const double scale = referenceScale(in);
  options = options.resolved(scale);

  std::vector<float> q;
  std::string device = "C++ reference";
  gpu::crf::DenseCrfReport report;
  if (a.reference) {
    const auto t0 = std::chrono::steady_clock::now();
    const gpu::crf::NeighborGraph g1 = gpu::crf::buildNeighborGraph(in, options, 1);
    const gpu::crf::NeighborGraph g2 = gpu::crf::buildNeighborGraph(in, options, 2);
    const auto t1 = std::chrono::steady_clock::now();
    q = gpu::crf::meanField(in, options, g1, g2);
    const auto t2 = std::chrono::steady_clock::now();
    report.graph_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    report.iterations_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
    report.total_ms = std::chrono::duration<double, std::milli>(t2 - t0).count();
    report.edges[0] = g1.index.size(), report.edges[1] = g2.index.size();
  } else {
    gpu::Context context({.device = a.device});
    device = context.info().name;
    q = gpu::crf::DenseCrf(context, in.classes, options).run(in, &report);
  }

  const size_t n = in.size(), m = static_cast<size_t>(in.classes);
  std::vector<double> label(n), confidence(n);
  size_t changed = 0;
  for (size_t i = 0; i < n; ++i) {
    const float* row = &q[i * m];
    const size_t best = static_cast<size_t>(std::max_element(row, row + m) - row);
    const float* p = &in.probability[i * m];
    changed += best != static_cast<size_t>(std::max_element(p, p + m) - p);
    label[i] = static_cast<double>(best);
    confidence[i] = row[best];
  }
  table.addColumn({"label", "uchar"}, label);
  table.addColumn({"confidence", "float"}, confidence);
  for (size_t c = 0; c < m; ++c) {
    std::vector<double> column(n);
    for (size_t i = 0; i < n; ++i) column[i] = q[i * m + c];
    table.addColumn({"q_" + std::to_string(c), "float"}, column);
  }
  table.comments.push_back("semap crf: " + options.toJson().dump());
  map::writePly(a.output, table);
  std::cout << nlohmann::json{{"points", n},
                              {"classes", m},
                              {"labels_changed", changed},
                              {"reference_scale", scale},
                              {"options", options.toJson()},
                              {"device", device},
                              {"graph_on_gpu", report.graph_on_gpu},
                              {"graph_ms", report.graph_ms},
                              {"iterations_ms", report.iterations_ms},
                              {"total_ms", report.total_ms},
                              {"edges", {report.edges[0], report.edges[1]}},
                              {"output", a.output}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

}  // namespace

Command addCrfCommand(CLI::App& root) {
  auto a = std::make_shared<CrfArgs>();
  CLI::App* app = root.add_subcommand("crf", "Run the 3-D dense CRF on a labelled PLY point cloud");
  addVersionFlag(*app);
  app->add_option("input", a->input, "PLY with x y z [nx ny nz] prob_0 .. prob_{M-1}")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("-o,--output", a->output, "Output PLY (adds label, confidence, q_*)")->required();
  app->add_option("--options", a->options_file, "CRF options as JSON (see README)");
  app->add_flag("--reference", a->reference, "Run the C++ reference instead of the GPU");
  app->add_option("--device", a->device, "Vulkan device: an index or part of its name");
  return {"crf", app, [a] { return runCrf(*a); }};
}

}  // namespace semap::app

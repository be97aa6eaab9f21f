// `semap crf IN.ply -o OUT.ply`: the 3-D dense CRF on a labelled point cloud. Input: x y z,
// optional nx ny nz, prob_0 .. prob_{M-1} (rows summing to 1). Output: the same points in the
// same order with every input property, plus label, confidence and q_0 .. q_{M-1}.
// It runs on the best Vulkan device there is: measured faster than the C++ path on every
// device at hand, lavapipe included (docs/benchmarks.md); the C++ path on all cores where no
// Vulkan device is usable, or with --reference. The JSON report names which ran.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "core/latency.h"
#include "gpu/context.h"
#include "gpu/crf/crf_gpu.h"
#include "gpu/crf/crf_reference.h"
#include "gpu/crf/dense_crf.h"
#include "gpu/device_info.h"
#include "map/crf_cloud.h"
#include "map/ply.h"

namespace semap::app {
namespace {

struct CrfArgs {
  std::string input, output, options_file, device;
  bool reference = false;
};

// The C++ path: both graphs and the iterations on all cores.
std::vector<float> runReference(const gpu::crf::CrfInput& in, const gpu::crf::CrfOptions& options,
                                gpu::crf::DenseCrfReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  const gpu::crf::NeighbourGraph g1 = gpu::crf::buildNeighbourGraph(in, options, 1);
  const gpu::crf::NeighbourGraph g2 = gpu::crf::buildNeighbourGraph(in, options, 2);
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<float> q = gpu::crf::meanField(in, options, g1, g2);
  const auto t2 = std::chrono::steady_clock::now();
  report->graph_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  report->iterations_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
  report->total_ms = std::chrono::duration<double, std::milli>(t2 - t0).count();
  report->edges[0] = g1.index.size(), report->edges[1] = g2.index.size();
  return q;
}

int runCrf(const CrfArgs& a) {
  const auto start = std::chrono::steady_clock::now();
  map::PlyTable table = map::readPly(a.input);
  const double read_ms = millisecondsSince(start);
  const auto convert_start = std::chrono::steady_clock::now();
  const gpu::crf::CrfInput in = map::crfInputFromPly(table, a.input);
  const double convert_ms = millisecondsSince(convert_start);
  double setup_ms = 0;
  gpu::crf::CrfOptions options;
  if (!a.options_file.empty()) options = gpu::crf::CrfOptions::fromFile(a.options_file);
  options.validate(in.classes);
  const double scale = map::referenceScale(in);
  options = options.resolved(scale);

  std::vector<float> q;
  std::string device = "C++ reference";
  gpu::crf::DenseCrfReport report;
  std::unique_ptr<gpu::Context> context;
  if (!a.reference) {
    const auto setup_start = std::chrono::steady_clock::now();
    try {
      context = std::make_unique<gpu::Context>(gpu::ContextOptions{.device = a.device});
    } catch (const std::exception& error) {
      // Without a device asked for, no usable Vulkan device means the C++ path; a device the
      // user named (--device or SEMAP_VK_DEVICE) must be there.
      if (!a.device.empty() || !gpu::deviceSelectorFromEnvironment().empty()) throw;
      device = std::string("C++ on all cores (no Vulkan device: ") + error.what() + ")";
    }
    setup_ms = millisecondsSince(setup_start);
  }
  if (context) {
    device = context->info().name;
    const auto setup_start = std::chrono::steady_clock::now();
    gpu::crf::DenseCrf crf(*context, in.classes, options);
    setup_ms += millisecondsSince(setup_start);
    q = crf.run(in, &report);
  } else {
    q = runReference(in, options, &report);
  }

  const size_t n = in.size(), m = static_cast<size_t>(in.classes);
  // The labels, their confidences and Q follow the input's columns in every row, made as the
  // rows are written.
  map::PlyAppendedColumns appended{{{"label", "uchar"}, {"confidence", "float"}}, {}};
  for (size_t c = 0; c < m; ++c) appended.properties.push_back({"q_" + std::to_string(c), "float"});
  size_t changed = 0;  // labels other than the input's most probable class
  appended.fill = [&](size_t first, size_t count, double* out) {
    for (size_t i = first; i < first + count; ++i, out += m + 2) {
      const float* row = &q[i * m];
      const float* p = &in.probability[i * m];
      const size_t best = static_cast<size_t>(std::max_element(row, row + m) - row);
      changed += best != static_cast<size_t>(std::max_element(p, p + m) - p);
      out[0] = static_cast<double>(best);
      out[1] = row[best];
      std::copy_n(row, m, out + 2);
    }
  };
  table.comments.push_back("semap crf: " + options.toJson().dump());
  const auto write_start = std::chrono::steady_clock::now();
  map::writePly(a.output, table, appended);
  const double write_ms = millisecondsSince(write_start);
  std::cout << nlohmann::json{{"points", n},
                              {"classes", m},
                              {"labels_changed", changed},
                              {"reference_scale", scale},
                              {"options", options.toJson()},
                              {"device", device},
                              {"graph_on_gpu", report.graph_on_gpu},
                              {"order_ms", report.order_ms},
                              {"graph_ms", report.graph_ms},
                              {"graph_device_ms", report.graph_device_ms},
                              {"iterations_ms", report.iterations_ms},
                              {"total_ms", report.total_ms},
                              {"read_ms", read_ms},
                              {"input_ms", convert_ms},
                              {"device_setup_ms", setup_ms},
                              {"write_ms", write_ms},
                              {"wall_ms", millisecondsSince(start)},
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
  app->add_flag("--reference", a->reference, "Run the C++ path instead of the Vulkan device");
  app->add_option("--device", a->device,
                  "Vulkan device: an index or part of its name (default: the best device, or the "
                  "C++ path when no Vulkan device is usable)");
  return {"crf", app, [a] { return runCrf(*a); }};
}

}  // namespace semap::app

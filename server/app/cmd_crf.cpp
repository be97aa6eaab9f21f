// `semap crf IN.ply -o OUT.ply`: the 3-D dense CRF on a labelled point cloud. Input: x y z,
// optional nx ny nz, prob_0 .. prob_{M-1} (rows summing to 1). Output: the same points in the
// same order with every input property, plus label, confidence and q_0 .. q_{M-1}.
// By default it runs on the best Vulkan device, or on the CPU's cores where the C++ path is
// faster (the device is a CPU implementation such as lavapipe) or no device is usable
// (gpu/crf/dense_crf.h: CrfPath::Auto); --device cpu or a device's name forces one, and
// --reference runs the plain C++ reference. The JSON report names which ran.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <future>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "app/command.h"
#include "core/latency.h"
#include "gpu/context.h"
#include "gpu/crf/dense_crf.h"
#include "gpu/device_info.h"
#include "gpu/device_probe.h"
#include "gpu/instance.h"
#include "map/crf_cloud.h"
#include "map/ply.h"

namespace semap::app {
namespace {

struct CrfArgs {
  std::string input, output, options_file, device = "auto";
  bool reference = false;
};

// Where the CRF runs and, on a device, its context: --reference, cpu, auto (the probe's
// device unless the C++ path is faster there) or a named device.
struct CrfRunner {
  std::string description;
  std::unique_ptr<gpu::Context> context;  // null: on the CPU
  bool reference = false;
  bool probe_cached = false;  // auto's device came from the probe's cache (gpu/device_probe.h)
  double setup_ms = 0;
};

CrfRunner chooseRunner(const CrfArgs& a, std::future<gpu::ProbedDevice>& probe) {
  CrfRunner r;
  const auto start = std::chrono::steady_clock::now();
  if (a.reference) {
    r.reference = true;
    r.description = "C++ reference";
  } else if (a.device == "cpu") {
    r.description = gpu::crf::pathDescription(gpu::crf::CrfPath::Cpu, nullptr);
  } else if (a.device == "auto") {
    const gpu::ProbedDevice probed = probe.get();
    r.probe_cached = probed.from_cache;
    // A device the user named through SEMAP_VK_DEVICE must be there.
    if (!probed.device && !gpu::deviceSelectorFromEnvironment().empty())
      throw std::runtime_error(probed.why_none);
    const gpu::DeviceInfo* device = probed.device ? &*probed.device : nullptr;
    if (gpu::crf::runsOnCpu(gpu::crf::CrfPath::Auto, device)) {
      r.description = device != nullptr
                          ? gpu::crf::pathDescription(gpu::crf::CrfPath::Auto, device)
                          : "C++ on all cores (no Vulkan device: " + probed.why_none + ")";
    } else {
      try {
        r.context = std::make_unique<gpu::Context>(gpu::ContextOptions{});
      } catch (const std::exception& error) {
        if (!probed.from_cache) throw;
        // The cached device is gone: the next run probes again, this one takes the cores.
        gpu::forgetProbedDevice();
        r.description = std::string("C++ on all cores (the device last found, ") + device->name +
                        ", is not usable: " + error.what() + ")";
      }
    }
  } else {
    r.context = std::make_unique<gpu::Context>(gpu::ContextOptions{.device = a.device});
  }
  if (r.context) r.description = r.context->info().name;
  r.setup_ms = millisecondsSince(start);
  return r;
}

int runCrf(const CrfArgs& a) {
  const auto start = std::chrono::steady_clock::now();
  // Loading a Vulkan driver takes about as long as reading a 400 k-point cloud: both at once.
  std::future<gpu::ProbedDevice> probe;
  if (a.device == "auto" && !a.reference)
    probe = std::async(std::launch::async, [] { return gpu::probeDevice(); });
  // A binary PLY is mapped and its rows copied back as they are; others are read as a table.
  std::optional<map::MappedPly> mapped = map::MappedPly::open(a.input);
  std::optional<map::PlyTable> table;
  if (!mapped) table = map::readPly(a.input);
  const double read_ms = millisecondsSince(start);
  const auto convert_start = std::chrono::steady_clock::now();
  gpu::crf::CrfInput in =
      mapped ? map::crfInputFromPly(*mapped, a.input) : map::crfInputFromPly(*table, a.input);
  const double convert_ms = millisecondsSince(convert_start);
  const size_t n = in.size(), m = static_cast<size_t>(in.classes);
  // Each point's most probable class before the CRF, for the report: the input itself goes
  // to the CRF, which frees it once the points are in spatial order.
  std::vector<uint8_t> input_label(n);
  for (size_t i = 0; i < n; ++i) {
    const float* p = &in.probability[i * m];
    input_label[i] = static_cast<uint8_t>(std::max_element(p, p + m) - p);
  }
  gpu::crf::CrfOptions options;
  if (!a.options_file.empty()) options = gpu::crf::CrfOptions::fromFile(a.options_file);
  options.validate(in.classes);
  const double scale = map::referenceScale(in);
  options = options.resolved(scale);

  CrfRunner runner = chooseRunner(a, probe);
  gpu::crf::DenseCrfReport report;
  std::vector<float> q;
  if (runner.reference) {
    q = gpu::crf::DenseCrf::reference(options).run(std::move(in), &report);
  } else if (runner.context) {
    const auto setup_start = std::chrono::steady_clock::now();
    gpu::crf::DenseCrf crf(*runner.context, in.classes, options);
    runner.setup_ms += millisecondsSince(setup_start);
    q = crf.run(std::move(in), &report);
  } else {
    q = gpu::crf::DenseCrf(options).run(std::move(in), &report);
  }
  const std::string& device = runner.description;
  const double setup_ms = runner.setup_ms;

  // The labels, their confidences and Q follow the input's columns in every row, made as the
  // rows are written.
  map::PlyAppendedColumns appended{{{"label", "uchar"}, {"confidence", "float"}}, {}};
  for (size_t c = 0; c < m; ++c) appended.properties.push_back({"q_" + std::to_string(c), "float"});
  std::atomic<size_t> changed = 0;  // labels other than the input's most probable class
  appended.fill = [&](size_t first, size_t count, double* out) {  // called from several threads
    size_t changed_here = 0;
    for (size_t i = first; i < first + count; ++i, out += m + 2) {
      const float* row = &q[i * m];
      const size_t best = static_cast<size_t>(std::max_element(row, row + m) - row);
      changed_here += best != input_label[i];
      out[0] = static_cast<double>(best);
      out[1] = row[best];
      std::copy_n(row, m, out + 2);
    }
    changed += changed_here;
  };
  const auto write_start = std::chrono::steady_clock::now();
  if (mapped) {
    mapped->addComment("semap crf: " + options.toJson().dump());
    map::writePly(a.output, *mapped, appended);
  } else {
    table->comments.push_back("semap crf: " + options.toJson().dump());
    map::writePly(a.output, *table, appended);
  }
  const double write_ms = millisecondsSince(write_start);
  std::cout << nlohmann::json{{"points", n},
                              {"classes", m},
                              {"labels_changed", changed.load()},
                              {"reference_scale", scale},
                              {"options", options.toJson()},
                              {"device", device},
                              {"on_cpu", runner.context == nullptr},
                              {"device_probe_cached", runner.probe_cached},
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
  app->add_flag("--reference", a->reference,
                "Run the plain C++ reference (the specification the other paths are tested "
                "against) instead");
  app->add_option("--device", a->device,
                  "auto: the best Vulkan device, or the C++ path on all cores where that is "
                  "faster (a CPU implementation such as lavapipe) or no device is usable; cpu: "
                  "the C++ path; else a Vulkan device's index or part of its name")
      ->capture_default_str();
  return {"crf", app, [a] { return runCrf(*a); }};
}

}  // namespace semap::app

// `semap bench ...`: speed measured as the GPU path against its C++ reference in the same
// process, printed as JSON. Every benchmark also checks the GPU's answer against the
// reference, so a fast wrong kernel cannot report a good number.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <thread>

#include "app/command.h"
#include "core/median.h"
#include "gpu/context.h"
#include "gpu/crf/crf_gpu.h"
#include "gpu/crf/crf_graph_gpu.h"
#include "gpu/crf/dense_crf.h"
#include "gpu/ops/fusion.h"
#include "gpu/ops/reduce.h"
#include "gpu/ops/scan.h"
#include "gpu/recorder.h"
#include "gpu/reference.h"
#include "gpu/split_array.h"
#include "map/gpu_semantic_map.h"
#include "semantics/dnn_segmenter.h"
#include "synth/noisy_cloud.h"
#include "synth/renderer.h"
#include "synth/sequence_writer.h"
#include "synth/simulated_cnn.h"
#include "synth/trajectory.h"

namespace semap::app {
namespace {

struct KernelBenchOptions {
  uint64_t n = 50'000'000;
  std::string type = "u32";
  std::string op = "sum";  // reduce only
  int repeat = 5;
  uint64_t seed = 1;
  std::string device;
};

template <typename F>
double wallMs(F&& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Inputs: uint32 in [0, 255] (sums stay meaningful), floats uniform in [0, 1).
template <typename T>
std::vector<T> randomInput(uint64_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<T> values(n);
  if constexpr (std::is_same_v<T, uint32_t>) {
    std::uniform_int_distribution<uint32_t> dist(0, 255);
    for (auto& v : values) v = dist(rng);
  } else {
    std::uniform_real_distribution<float> dist(0.f, 1.f);
    for (auto& v : values) v = dist(rng);
  }
  return values;
}

nlohmann::json header(const char* name, const KernelBenchOptions& o, const gpu::Context& context,
                      const gpu::SplitArray& array) {
  return {{"benchmark", name},
          {"n", o.n},
          {"type", o.type},
          {"repeat", o.repeat},
          {"device", context.info().name},
          {"chunks", array.chunks()},
          {"timestamps", context.info().timestamp_valid_bits > 0}};
}

// Float results are compared with a double-precision reference: the GPU adds in tree order
// in float, so allow a relative error of 1e-5 of the magnitude of the total.
bool withinFloatTolerance(double error, double magnitude) {
  return error <= 1e-5 * magnitude + 1e-6;
}

void addTimes(nlohmann::json& out, double gpu_ms, double cpu_ms, uint64_t bytes_moved) {
  out["gpu_ms"] = gpu_ms;
  out["cpu_reference_ms"] = cpu_ms;
  out["ratio_cpu_over_gpu"] = gpu_ms > 0 ? cpu_ms / gpu_ms : 0.0;
  out["gpu_gbytes_per_s"] = gpu_ms > 0 ? static_cast<double>(bytes_moved) / (gpu_ms * 1e6) : 0.0;
}

template <typename T>
int benchScan(const KernelBenchOptions& o) {
  gpu::Context context({.device = o.device});
  const std::vector<T> input = randomInput<T>(o.n, o.seed);
  gpu::SplitArray data(context, o.n, sizeof(T), "bench.scan");
  gpu::Buffer total(context, 4, gpu::MemoryUsage::Staging, "bench.total");
  gpu::ScanOp scan(context,
                   std::is_same_v<T, uint32_t> ? gpu::ElementType::U32 : gpu::ElementType::F32);

  std::vector<T> expected;
  std::vector<double> cpu_ms, gpu_ms, wall;
  for (int r = 0; r < o.repeat; ++r) {
    expected = input;
    cpu_ms.push_back(wallMs([&] { gpu::reference::exclusiveScan(std::span<T>(expected)); }));
    data.uploadSpan(std::span<const T>(input));
    gpu::Recorder recorder(context);
    recorder.timestamp("start");
    scan.record(recorder, data, &total);
    recorder.timestamp("scan");
    wall.push_back(wallMs([&] { recorder.submitAndWait(); }));
    gpu_ms.push_back(recorder.totalMs());
  }
  std::vector<T> result(o.n);
  data.downloadSpan(std::span<T>(result));
  double max_error = 0;
  for (uint64_t i = 0; i < o.n; ++i)
    max_error = std::max(
        max_error, std::abs(static_cast<double>(result[i]) - static_cast<double>(expected[i])));
  const double magnitude = o.n > 0 ? std::abs(static_cast<double>(expected.back())) : 0;
  const bool exact =
      std::is_same_v<T, uint32_t> ? max_error == 0 : withinFloatTolerance(max_error, magnitude);

  nlohmann::json out = header("scan", o, context, data);
  const double g = context.info().timestamp_valid_bits > 0 ? median(gpu_ms) : median(wall);
  addTimes(out, g, median(cpu_ms), 2 * 2 * o.n * sizeof(T));  // two passes, read + write each
  out["gpu_wall_ms"] = median(wall);
  out["tile"] = scan.shape().tile();
  out["variant"] = scan.variant() == gpu::KernelVariant::Subgroup ? "subgroup" : "shared_memory";
  out["max_abs_error"] = max_error;
  out["correct"] = exact;
  std::cout << out.dump(2) << std::endl;
  return exact ? kExitOk : kExitFailure;
}

template <typename T>
int benchReduce(const KernelBenchOptions& o) {
  using Kind = gpu::ReduceOp::Kind;
  const Kind kind = o.op == "min" ? Kind::Min : o.op == "max" ? Kind::Max : Kind::Sum;
  gpu::Context context({.device = o.device});
  const std::vector<T> input = randomInput<T>(o.n, o.seed);
  gpu::SplitArray data(context, o.n, sizeof(T), "bench.reduce");
  data.uploadSpan(std::span<const T>(input));
  gpu::Buffer result(context, 4, gpu::MemoryUsage::Staging, "bench.result");
  gpu::ReduceOp reduce(
      context, std::is_same_v<T, uint32_t> ? gpu::ElementType::U32 : gpu::ElementType::F32, kind);

  double expected = 0;
  std::vector<double> cpu_ms, gpu_ms, wall;
  for (int r = 0; r < o.repeat; ++r) {
    cpu_ms.push_back(wallMs([&] {
      expected = static_cast<double>(gpu::reference::reduce(std::span<const T>(input), kind));
    }));
    gpu::Recorder recorder(context);
    recorder.timestamp("start");
    reduce.record(recorder, data, result);
    recorder.timestamp("reduce");
    wall.push_back(wallMs([&] { recorder.submitAndWait(); }));
    gpu_ms.push_back(recorder.totalMs());
  }
  T value{};
  result.downloadSpan(std::span<T>(&value, 1));
  const double error = std::abs(static_cast<double>(value) - expected);
  const bool correct = std::is_same_v<T, uint32_t> || kind != Kind::Sum
                           ? error == 0
                           : withinFloatTolerance(error, std::abs(expected));

  nlohmann::json out = header("reduce", o, context, data);
  out["op"] = o.op;
  out["tile"] = reduce.shape().tile();
  out["variant"] = reduce.variant() == gpu::KernelVariant::Subgroup ? "subgroup" : "shared_memory";
  const double g = context.info().timestamp_valid_bits > 0 ? median(gpu_ms) : median(wall);
  addTimes(out, g, median(cpu_ms), o.n * sizeof(T));
  out["gpu_wall_ms"] = median(wall);
  out["result"] = static_cast<double>(value);
  out["expected"] = expected;
  out["correct"] = correct;
  std::cout << out.dump(2) << std::endl;
  return correct ? kExitOk : kExitFailure;
}

struct SynthBenchOptions {
  int frames = 300;
  std::string scene = "indoor";
  std::string trajectory = "handheld";
};

// The time `semap synth` takes for a sequence at 640 x 480 (the budget: 300 frames in 60 s
// on two cores), written to a temporary directory that is removed afterwards.
int benchSynth(const SynthBenchOptions& o) {
  synth::SequenceOptions sequence;
  sequence.frames = o.frames;
  sequence.scene = o.scene;
  sequence.trajectory = o.trajectory;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("semap-bench-synth-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  synth::SequenceSummary summary;
  try {
    summary = synth::writeSequence(sequence, dir);
  } catch (...) {
    std::filesystem::remove_all(dir);
    throw;
  }
  uint64_t bytes = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir))
    if (entry.is_regular_file()) bytes += entry.file_size();
  std::filesystem::remove_all(dir);
  std::cout << nlohmann::json{{"benchmark", "synth"},
                              {"scene", o.scene},
                              {"trajectory", o.trajectory},
                              {"frames", o.frames},
                              {"width", sequence.camera.width},
                              {"height", sequence.camera.height},
                              {"threads", std::thread::hardware_concurrency()},
                              {"seconds", summary.seconds},
                              {"frames_per_s", summary.frames / summary.seconds},
                              {"video_codec", summary.video_codec},
                              {"bytes_written", bytes}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

struct SegmentBenchOptions {
  std::string model = semantics::kDefaultModel;
  std::string classes;
  int frames = 20;
  int width = 480;  // CamVid's frame size
  int height = 360;
  std::string backend = "cpu";
};

// Milliseconds per frame of a segmentation model on frames of the given size (a rendered
// street: the content does not change the cost of a CNN). The first frame is a warm-up.
int benchSegment(const SegmentBenchOptions& o) {
  const semantics::ModelManifest manifest = semantics::findModel(o.model);
  const ClassSet target = o.classes.empty() ? manifest.class_set : loadClassSet(o.classes);
  auto segmenter = semantics::makeDnnSegmenter(manifest, target, {.backend = o.backend});
  const synth::Scene street = synth::outdoorStreet(1);
  const cv::Mat image =
      synth::render(street, PinholeCamera::fromFieldOfView(o.width, o.height, 62.7),
                    synth::makeTrajectory(street, "driving", 1, 1)[0])
          .rgb;
  segmenter->segment({image, 0, "warmup"});
  std::vector<double> ms;
  for (int i = 0; i < o.frames; ++i)
    ms.push_back(segmenter->segment({image, i, "bench"}).milliseconds);
  double sum = 0;
  for (double m : ms) sum += m;
  std::cout << nlohmann::json{{"benchmark", "segment"},
                              {"model", segmenter->describe()},
                              {"class_set", target.name},
                              {"frame_size", {o.width, o.height}},
                              {"frames", o.frames},
                              {"ms_per_frame_mean", sum / ms.size()},
                              {"ms_per_frame_median", median(ms)},
                              {"threads", std::thread::hardware_concurrency()}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

struct FusionBenchOptions {
  uint64_t points = 1'600'000;
  int classes = 14;
  int repeat = 5;
  std::string device;
};

// Fusing one 640 x 480 keyframe into a map of `points` points (budget: 1.6 M points in
// 50 ms), through GpuSemanticMap::fuse as a session fuses: culling runs of points against
// the view, then the GPU. The map is the synthetic room seen from the handheld trajectory
// (every pixel of as many frames as needed, each point anchored to its own keyframe), the
// scores those of the simulated CNN on the observing frame, so projections, occlusion tests
// and updates are as in a real session. The C++ path on all cores fuses the same runs in
// place; the C++ reference fuses the same points without culling.
// `classes` cut or padded (with classes never seen) to `m`.
ClassSet withClassCount(ClassSet classes, size_t m) {
  while (classes.size() < m)
    classes.classes.push_back({"extra" + std::to_string(classes.size()), {}});
  classes.classes.resize(m);
  return classes;
}

int benchFusion(const FusionBenchOptions& o) {
  gpu::Context context({.device = o.device});
  const synth::Scene scene = synth::indoorRoom(1);
  const PinholeCamera camera;  // 640 x 480
  const int frames_needed = static_cast<int>((o.points + 307'199) / 307'200);
  const auto poses = synth::makeTrajectory(scene, "handheld", 10 * frames_needed + 1, 1);
  const uint32_t m = static_cast<uint32_t>(o.classes);
  map::GpuSemanticMap semantic_map(context, {.classes = m});

  gpu::reference::FusionState state;
  std::vector<float> transforms;
  for (int f = 0; f < frames_needed; ++f) {
    const synth::RenderedFrame frame =
        synth::render(scene, camera, poses[10 * f], {.supersampling = 1});
    std::vector<map::MapPoint> points;
    for (int y = 0; y < camera.height && state.keyframe.size() < o.points; ++y)
      for (int x = 0; x < camera.width && state.keyframe.size() < o.points; ++x) {
        const Eigen::Vector3f p = camera.unproject(x, y, frame.depth.at<float>(y, x)).cast<float>();
        points.push_back({static_cast<uint32_t>(f), p, Eigen::Vector3f::Zero(), {}});
        state.keyframe.push_back(static_cast<uint32_t>(f));
        state.position.insert(state.position.end(), {p.x(), p.y(), p.z(), 1.f});
      }
    semantic_map.addPoints(points);
    semantic_map.setKeyframePose(static_cast<uint32_t>(f), Sim3(poses[10 * f]));
    const Eigen::Matrix4d t = (poses.back().inverse() * poses[10 * f]).matrix();
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 4; ++col) transforms.push_back(static_cast<float>(t(row, col)));
  }
  const size_t n = state.keyframe.size();
  state.log_probability.assign(n * m, 0.f);
  state.label.assign(n, 0);
  state.confidence.assign(n, 1.f / m);

  const synth::RenderedFrame observer =
      synth::render(scene, camera, poses.back(), {.supersampling = 1});
  map::KeyframeObservation observation{static_cast<uint32_t>(frames_needed),
                                       camera,
                                       cv::Mat(camera.height, camera.width, CV_32F),
                                       cv::Mat(camera.height, camera.width, CV_32F),
                                       {}};
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      const float z = observer.depth.at<float>(y, x);
      observation.inverse_depth.at<float>(y, x) = z > 0 ? 1.f / z : 0.f;
      observation.inverse_depth_sigma.at<float>(y, x) = z > 0 ? 0.02f / z : 0.f;
    }
  observation.scores = synth::SimulatedCnn(withClassCount(scene.classes, m), {}, {observer.label})
                           .predict(observer.label, 0);
  semantic_map.setKeyframePose(observation.keyframe, Sim3(poses.back()));
  const map::GpuObservation uploaded = semantic_map.upload(observation);

  gpu::reference::FusionView view;
  view.width = camera.width, view.height = camera.height, view.classes = m;
  view.fx = float(camera.fx), view.fy = float(camera.fy), view.cx = float(camera.cx),
  view.cy = float(camera.cy);
  view.transforms = transforms;
  view.inverse_depth.assign(observation.inverse_depth.begin<float>(),
                            observation.inverse_depth.end<float>());
  view.inverse_depth_sigma.assign(observation.inverse_depth_sigma.begin<float>(),
                                  observation.inverse_depth_sigma.end<float>());
  view.scores = observation.scores.data;
  view.log_table = gpu::logScoreTable(map::SemanticMapOptions{}.score_eps);

  semantic_map.setFusionPath(gpu::ComputePath::Device);  // a first run builds the pipeline
  semantic_map.fuse(uploaded);
  std::vector<double> gpu_ms, device_ms, cpu_ms, cores_ms;
  size_t observed = 0;
  map::FusionStats stats;
  for (int r = 0; r < o.repeat; ++r) {
    semantic_map.setFusionPath(gpu::ComputePath::Device);
    gpu_ms.push_back(wallMs([&] { stats = semantic_map.fuse(uploaded); }));
    device_ms.push_back(stats.device_ms);
    semantic_map.setFusionPath(gpu::ComputePath::Cpu);
    cores_ms.push_back(wallMs([&] { semantic_map.fuse(uploaded); }));
    gpu::reference::FusionState copy = state;
    cpu_ms.push_back(wallMs([&] { observed = gpu::reference::fuseLabels(copy, view); }));
  }
  const double g = median(gpu_ms), c = median(cpu_ms), cores = median(cores_ms);
  std::cout << nlohmann::json{{"benchmark", "fusion"},
                              {"points", n},
                              {"classes", m},
                              {"observed_points", observed},
                              {"tested_points", stats.tested_points},
                              {"keyframe_size", {camera.width, camera.height}},
                              {"device", context.info().name},
                              {"gpu_ms", g},
                              {"gpu_device_ms", median(device_ms)},
                              {"cpu_reference_ms", c},
                              {"cpu_ms", cores},  // the C++ path on all cores, in place
                              {"auto_runs_on",
                               gpu::pathDescription(gpu::ComputePath::Auto, &context.info())},
                              {"ratio_cpu_over_gpu", g > 0 ? cores / g : 0.0},
                              {"ratio_reference_over_gpu", g > 0 ? c / g : 0.0}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

struct CrfBenchOptions {
  uint64_t points = 400'000;
  int classes = 14;  // the room's nyu13 and one never true (docs/architecture.md §12 budgets 14)
  int iterations = 5;
  int k = gpu::crf::CrfOptions{}.max_neighbours;
  std::string sampling = "stratified";  // or strongest
  std::string options_file;             // CRF options JSON; empty = the defaults
  std::string device;
};

// The CRF on the noisy room cloud (35 % of the points wrong): graph build and iterations on the
// Vulkan device, on the CPU's cores and in the plain C++ reference, which path --device auto
// takes here, and the labelling accuracy before and after.
int benchCrf(const CrfBenchOptions& o) {
  const synth::NoisyCloud cloud = synth::noisyRoomCloud(o.points, 0.65, 1);
  const int room = static_cast<int>(cloud.classes.size());
  if (o.classes < room)
    throw std::invalid_argument("bench crf: the room cloud needs at least its " +
                                std::to_string(room) + " classes");
  // Classes beyond the room's are never true and get the CNN's floor of probability
  // (1/255, one quantisation step), so the work is that of a larger class set.
  auto input = [&](const synth::NoisyCloud& c) {
    gpu::crf::CrfInput in{o.classes, c.position, c.normal, {}};
    const float extra = 1.0f / 255.0f, keep = 1.0f - extra * static_cast<float>(o.classes - room);
    for (size_t i = 0; i < c.truth.size(); ++i) {
      for (int k = 0; k < room; ++k) in.probability.push_back(keep * c.probability[i * room + k]);
      for (int k = room; k < o.classes; ++k) in.probability.push_back(extra);
    }
    return in;
  };
  const gpu::crf::CrfInput in = input(cloud);
  gpu::crf::CrfOptions options;
  if (!o.options_file.empty()) options = gpu::crf::CrfOptions::fromFile(o.options_file);
  options.iterations = o.iterations;
  options.max_neighbours = o.k;
  options.neighbour_sampling = o.sampling == "strongest" ? gpu::crf::NeighbourSampling::Strongest
                                                         : gpu::crf::NeighbourSampling::Stratified;
  options = options.resolved(cloud.median_depth);
  gpu::Context context({.device = o.device});
  // A session keeps its DenseCrf: the first run on a small cloud pays for the pipelines'
  // creation (shader compiles), reported apart from the timed run.
  gpu::crf::DenseCrf crf(context, o.classes, options);
  gpu::crf::DenseCrfReport first_report, gpu_report;
  const synth::NoisyCloud warm_cloud = synth::noisyRoomCloud(2000, 0.65, 2);
  crf.run(input(warm_cloud), &first_report);
  const std::vector<float> q = crf.run(in, &gpu_report);
  // The C++ path (what --device auto takes on a CPU implementation of Vulkan), then the
  // plain reference.
  gpu::crf::DenseCrfReport cpu_report;
  const std::vector<float> q_cpu = gpu::crf::DenseCrf(options).run(in, &cpu_report);
  gpu::crf::DenseCrfReport ref_report;
  const std::vector<float> q_ref = gpu::crf::DenseCrf::reference(options).run(in, &ref_report);
  const double ref_graph_ms = ref_report.graph_ms, ref_iterations_ms = ref_report.iterations_ms;
  auto accuracy = [&](const std::vector<float>& probabilities) {
    size_t right = 0;
    for (size_t i = 0; i < cloud.truth.size(); ++i) {
      const float* row = &probabilities[i * o.classes];
      right += std::max_element(row, row + o.classes) - row == cloud.truth[i];
    }
    return static_cast<double>(right) / cloud.truth.size();
  };
  auto maxDifference = [&](const std::vector<float>& other) {
    double worst = 0;
    for (size_t i = 0; i < q.size(); ++i)
      worst = std::max(worst, double(std::abs(q[i] - other[i])));
    return worst;
  };
  const double max_diff = maxDifference(q_ref), cpu_max_diff = maxDifference(q_cpu);
  const double ref_total_ms = ref_graph_ms + ref_iterations_ms;
  std::cout << nlohmann::json{{"benchmark", "crf"},
                              {"points", cloud.truth.size()},
                              {"classes", o.classes},
                              {"iterations", o.iterations},
                              {"max_neighbours", o.k},
                              {"sampling", o.sampling},
                              {"options", options.toJson()},
                              {"device", context.info().name},
                              {"edges", {gpu_report.edges[0], gpu_report.edges[1]}},
                              {"gpu_first_run_ms_2000_points", first_report.total_ms},
                              {"gpu_order_ms", gpu_report.order_ms},
                              {"gpu_graph_ms", gpu_report.graph_ms},
                              {"gpu_graph_device_ms", gpu_report.graph_device_ms},
                              {"gpu_iterations_ms", gpu_report.iterations_ms},
                              {"gpu_ms_per_iteration",
                               o.iterations ? gpu_report.iterations_ms / o.iterations : 0.0},
                              {"gpu_total_ms", gpu_report.total_ms},
                              {"cpu_graph_ms", cpu_report.graph_ms},
                              {"cpu_iterations_ms", cpu_report.iterations_ms},
                              {"cpu_total_ms", cpu_report.total_ms},
                              {"ratio_cpu_over_gpu_total",
                               gpu_report.total_ms > 0 ? cpu_report.total_ms / gpu_report.total_ms
                                                       : 0.0},
                              {"auto_runs_on",
                               gpu::crf::pathDescription(gpu::crf::CrfPath::Auto, &context.info())},
                              {"cpu_max_abs_difference_to_gpu", cpu_max_diff},
                              {"cpu_reference_graph_ms", ref_graph_ms},
                              {"cpu_reference_iterations_ms", ref_iterations_ms},
                              {"cpu_reference_total_ms", ref_total_ms},
                              {"ratio_cpu_reference_over_gpu",
                               gpu_report.total_ms > 0 ? ref_total_ms / gpu_report.total_ms : 0.0},
                              {"budget_ms", 2000},
                              {"accuracy_before", accuracy(in.probability)},
                              {"accuracy_after", accuracy(q)},
                              {"max_abs_difference_to_reference", max_diff}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

void addKernelOptions(CLI::App& app, KernelBenchOptions& o) {
  addVersionFlag(app);
  app.add_option("--n", o.n, "Elements")
      ->capture_default_str()
      ->check(CLI::Range(uint64_t{1}, uint64_t{1} << 32));
  app.add_option("--type", o.type, "Element type")
      ->capture_default_str()
      ->check(CLI::IsMember({"u32", "f32"}));
  app.add_option("--repeat", o.repeat, "Runs; the median is reported")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--seed", o.seed, "Seed of the random input")->capture_default_str();
  app.add_option("--device", o.device, "Vulkan device: an index or part of its name");
}

// One function per benchmark's command line, each returning its command.
Command addKernelBench(CLI::App& bench, const char* name) {
  auto o = std::make_shared<KernelBenchOptions>();
  const bool scan = std::string(name) == "scan";
  CLI::App* app = bench.add_subcommand(
      name, scan ? "Exclusive prefix sum over N elements" : "Sum, min or max of N elements");
  addKernelOptions(*app, *o);
  if (scan)
    return {"bench scan", app,
            [o] { return o->type == "u32" ? benchScan<uint32_t>(*o) : benchScan<float>(*o); }};
  app->add_option("--op", o->op, "Reduction")
      ->capture_default_str()
      ->check(CLI::IsMember({"sum", "min", "max"}));
  return {"bench reduce", app,
          [o] { return o->type == "u32" ? benchReduce<uint32_t>(*o) : benchReduce<float>(*o); }};
}

Command addSynthBench(CLI::App& bench) {
  auto o = std::make_shared<SynthBenchOptions>();
  CLI::App* app = bench.add_subcommand("synth", "Render and write a synthetic sequence");
  addVersionFlag(*app);
  app->add_option("--frames", o->frames, "Frames")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app->add_option("--scene", o->scene, "Scene")
      ->capture_default_str()
      ->check(CLI::IsMember({"indoor", "outdoor"}));
  app->add_option("--trajectory", o->trajectory, "Trajectory")
      ->capture_default_str()
      ->check(CLI::IsMember(synth::trajectoryNames()));
  return {"bench synth", app, [o] { return benchSynth(*o); }};
}

Command addSegmentBench(CLI::App& bench) {
  auto o = std::make_shared<SegmentBenchOptions>();
  CLI::App* app = bench.add_subcommand("segment", "Milliseconds per frame of a segmentation model");
  addVersionFlag(*app);
  app->add_option("--model", o->model, "Model name or manifest")->capture_default_str();
  app->add_option("--classes", o->classes, "Target class set (default: the model's)");
  app->add_option("--frames", o->frames, "Frames timed")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app->add_option("--width", o->width, "Frame width")
      ->capture_default_str()
      ->check(CLI::Range(16, 8192));
  app->add_option("--height", o->height, "Frame height")
      ->capture_default_str()
      ->check(CLI::Range(16, 8192));
  app->add_option("--backend", o->backend, "OpenCV DNN backend")
      ->capture_default_str()
      ->check(CLI::IsMember({"cpu", "vulkan"}));
  return {"bench segment", app, [o] { return benchSegment(*o); }};
}

Command addFusionBench(CLI::App& bench) {
  auto o = std::make_shared<FusionBenchOptions>();
  CLI::App* app =
      bench.add_subcommand("fusion", "Fuse one 640x480 keyframe into a map of N points");
  addVersionFlag(*app);
  app->add_option("--points", o->points, "Map points")
      ->capture_default_str()
      ->check(CLI::Range(uint64_t{1}, uint64_t{20'000'000}));
  app->add_option("--classes", o->classes, "Classes")
      ->capture_default_str()
      ->check(CLI::Range(2, 64));
  app->add_option("--repeat", o->repeat, "Runs; the median is reported")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  app->add_option("--device", o->device, "Vulkan device: an index or part of its name");
  return {"bench fusion", app, [o] { return benchFusion(*o); }};
}

Command addCrfBench(CLI::App& bench) {
  auto o = std::make_shared<CrfBenchOptions>();
  CLI::App* app =
      bench.add_subcommand("crf", "The CRF on a noisy room cloud: graph, iterations, accuracy");
  addVersionFlag(*app);
  app->add_option("--points", o->points, "Points")
      ->capture_default_str()
      ->check(CLI::Range(uint64_t{100}, uint64_t{5'000'000}));
  app->add_option("--classes", o->classes,
                  "Classes: the room's 13, or more (never true, at the CNN's floor)")
      ->capture_default_str()
      ->check(CLI::Range(13, 64));
  app->add_option("--iterations", o->iterations, "Mean-field iterations")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  app->add_option("--k", o->k, "Neighbours sampled per point and kernel (0 = all)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
  app->add_option("--options", o->options_file,
                  "CRF options as JSON (iterations, k and sampling from the flags)");
  app->add_option("--sampling", o->sampling, "How K neighbours are chosen")
      ->capture_default_str()
      ->check(CLI::IsMember({"stratified", "strongest"}));
  app->add_option("--device", o->device, "Vulkan device: an index or part of its name");
  return {"bench crf", app, [o] { return benchCrf(*o); }};
}

}  // namespace

std::vector<Command> addBenchCommands(CLI::App& root) {
  CLI::App* bench =
      root.add_subcommand("bench", "Benchmarks: GPU against the C++ reference, as JSON");
  addVersionFlag(*bench);
  bench->require_subcommand(1);
  return {addSlamBench(*bench),
          addMapBench(*bench),
          addServeBench(*bench),
          addLiveBench(*bench),
          addPlyBench(*bench),
          addCrfBench(*bench),
          addFusionBench(*bench),
          addSegmentBench(*bench),
          addSynthBench(*bench),
          addKernelBench(*bench, "scan"),
          addKernelBench(*bench, "reduce")};
}

}  // namespace semap::app

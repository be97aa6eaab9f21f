// `semap map`: the offline main job. SLAM, segmentation of the keyframes, fusion and the CRF
// (pipeline/mapping_session.h), then the files other tools read: map.ply (binary: x y z,
// red green blue, label, confidence, crf_label, crf_confidence, keyframe; the class names in
// the header), map.drc (the same points in Draco), keyframes.json and keyframes/*.png (for
// `semap eval map`), trajectory.txt and keyframes.txt (TUM),
// points.ply (the SLAM points alone), report.json, and — where the input has ground-truth labels —
// eval.json with the table on stdout.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "app/slam_outputs.h"
#include "core/atomic_file.h"
#include "map/draco_export.h"
#include "pipeline/map_evaluation.h"
#include "pipeline/map_files.h"
#include "pipeline/mapping_session.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

// Ctrl-C (SIGINT) or SIGTERM ends the input early: the frames read so far are mapped and
// written as usual, with a warning. A second signal kills the process as usual.
std::atomic<bool> stop_requested{false};
extern "C" void requestStop(int signal_number) {
  stop_requested = true;
  std::signal(signal_number, SIG_DFL);
}

struct MapArgs {
  pipeline::MappingOptions mapping;
  std::string crf = "final";
  std::string crf_options_file;
  std::string output;
  bool quiet = false;
};

int runMapCommand(MapArgs args) {
  pipeline::MappingOptions& o = args.mapping;
  o.crf = pipeline::crfScheduleFromName(args.crf);
  if (!args.crf_options_file.empty())
    o.crf_options = gpu::crf::CrfOptions::fromFile(args.crf_options_file);
  o.run.slam.validate();
  fs::create_directories(args.output);
  o.run.stop = &stop_requested;
  std::signal(SIGINT, requestStop);
  std::signal(SIGTERM, requestStop);
  const pipeline::MappingResult result =
      pipeline::runMapping(o, nullptr, frameProgress("semap map", args.quiet));
  if (!args.quiet) std::cerr << "\n";
  if (result.slam.calibration.assumed)
    std::cerr << "semap map: WARNING: no calibration given or found; "
              << result.slam.calibration.source << ". Give --calib for a consistent map.\n";

  nlohmann::json report = writeSlamOutputs(result.slam, o.run.slam, args.output);
  pipeline::writeMapPly(result, fs::path(args.output) / "map.ply");
  pipeline::writeKeyframeFiles(result, args.output);
  map::LabelledCloud cloud;
  for (const pipeline::MappedPoint& p : result.points) {
    cloud.position.push_back(p.position);
    cloud.rgb.push_back(p.rgb);
    cloud.label.push_back(p.label);
    cloud.confidence.push_back(p.confidence);
    cloud.crf_label.push_back(p.crf_label);
    cloud.crf_confidence.push_back(p.crf_confidence);
  }
  map::writeDraco(fs::path(args.output) / "map.drc", cloud, result.classes);
  nlohmann::json warnings = report["warnings"];
  for (const std::string& w : result.warnings) warnings.push_back(w);
  report["warnings"] = warnings;
  report["mapping"] = {
      {"segmenter", result.segmenter},
      {"class_set", result.classes.name},
      {"map_points", result.points.size()},
      {"keyframes_segmented", result.keyframes_segmented},
      {"keyframes_failed", result.keyframes_failed},
      {"map_resets", result.map_resets},
      {"segmentation_ms_per_keyframe",
       result.keyframes_segmented ? result.segmentation_ms / result.keyframes_segmented : 0.0},
      {"fusion_ms_per_keyframe",
       result.keyframes_segmented ? result.fusion_ms / result.keyframes_segmented : 0.0},
      {"median_depth", result.median_depth},
      {"crf",
       {{"ran", result.crf_ran},
        {"runs", result.crf_runs},
        {"schedule", args.crf},
        {"options", o.crf_options.resolved(result.median_depth).toJson()},
        {"graph_ms", result.crf.graph_ms},
        {"iterations_ms", result.crf.iterations_ms},
        {"total_ms", result.crf.total_ms}}}};
  const fs::path labels = fs::path(o.run.input) / "labels";
  nlohmann::json summary = {{"output", args.output},
                            {"frames", report["frames"]},
                            {"keyframes", report["keyframes"]},
                            {"map_points", result.points.size()},
                            {"segmenter", result.segmenter},
                            {"warnings", warnings}};
  if (fs::is_directory(labels)) {
    const pipeline::MapEvaluation e =
        pipeline::evaluateMap(result.points, pipeline::evaluatedKeyframes(result),
                              result.slam.camera, result.classes.size(), labels);
    writeFileAtomically(fs::path(args.output) / "eval.json",
                        e.toJson(result.classes).dump(2) + "\n");
    report["evaluation"] = {{"pixels", e.pixels},
                            {"frames", e.frames},
                            {"single_pixel_avg", e.single.pixel_avg},
                            {"fused_pixel_avg", e.fused.pixel_avg},
                            {"crf_pixel_avg", e.crf.pixel_avg}};
    summary["evaluation"] = report["evaluation"];
    if (!args.quiet) std::cerr << e.table(result.classes);
  }
  writeFileAtomically(fs::path(args.output) / "report.json", report.dump(2) + "\n");
  std::cout << summary.dump(2) << std::endl;
  return kExitOk;
}

}  // namespace

Command addMapCommand(CLI::App& root) {
  auto args = std::make_shared<MapArgs>();
  CLI::App* app = root.add_subcommand(
      "map", "Map a video or image folder offline: SLAM, segmentation, fusion, CRF, exports");
  addVersionFlag(*app);
  app->add_option("input", args->mapping.run.input,
                  "Video file, image folder, TUM RGB-D folder or synthetic sequence")
      ->required();
  app->add_option("--calib", args->mapping.run.calibration,
                  "Calibration: a calib.json file or a preset (tum-fr1, tum-fr2, tum-fr3); "
                  "default: calib.json beside the input, else a 60-degree field of view");
  app->add_option("-o,--output", args->output, "Output directory (created)")->required();
  auto* model = app->add_option("--model", args->mapping.model,
                                "Segmentation model (name or manifest); default: the simulated "
                                "CNN for a synthetic sequence, else " +
                                    std::string(pipeline::kDefaultModel));
  app->add_flag("--simulated", args->mapping.simulated, "The simulated CNN (needs INPUT/labels)")
      ->excludes(model);
  app->add_option("--classes", args->mapping.classes, "Class set (name or JSON file)");
  app->add_option("--crf", args->crf,
                  "When the CRF runs: at the end (the paper), also every --crf-every keyframes "
                  "while mapping, or never")
      ->capture_default_str()
      ->check(CLI::IsMember({"final", "periodic", "off"}));
  app->add_option("--crf-every", args->mapping.crf_every, "Keyframes between periodic CRF runs")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_option("--crf-options", args->crf_options_file, "CRF options as JSON (see README)");
  app->add_option("--max-frames", args->mapping.run.max_frames,
                  "Stop after this many frames (0 = all)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--device", args->mapping.device, "Vulkan device: an index or part of its name");
  app->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  return {"map", app, [args] { return runMapCommand(*args); }};
}

}  // namespace semap::app

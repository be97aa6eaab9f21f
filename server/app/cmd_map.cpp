// `semap map`: the offline main job. SLAM, segmentation of the keyframes, fusion and the CRF
// (pipeline/mapping_session.h), then the files other tools read: map.ply (binary: x y z,
// red green blue, label, confidence, crf_label, crf_confidence, keyframe, dynamic; the class names
// in the header), map.drc (the same points in Draco), keyframes.json and keyframes/*.png (for
// `semap eval map`), trajectory.txt and keyframes.txt (TUM), map.mcap (the stream in Foxglove's
// schemas, foxglove/mcap_recorder.h),
// points.ply (the SLAM points alone), report.json, and — where the input has ground-truth labels —
// eval.json with the table on stdout.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include "app/command.h"
#include "app/map_outputs.h"
#include "app/session_segmenter.h"
#include "app/slam_outputs.h"
#include "foxglove/mcap_recorder.h"
#include "pipeline/mapping_session.h"
#include "semantics/model_manifest.h"
#include "stream/stream_publisher.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

struct MapArgs {
  pipeline::MappingOptions mapping;
  std::string output;
  bool print_options = false;
  bool quiet = false;
};

// A CLI11 transformer from an enum's name table (pipeline/mapping_options.h).
template <class E, size_t N>
CLI::CheckedTransformer enumNames(const std::array<std::pair<E, const char*>, N>& names) {
  std::map<std::string, E> map;
  for (const auto& [value, name] : names) map.emplace(name, value);
  return CLI::CheckedTransformer(map);
}

int runMapCommand(MapArgs args) {
  pipeline::MappingOptions& o = args.mapping;
  if (args.print_options) {
    std::cout << o.toJson().dump(2) << std::endl;
    return kExitOk;
  }
  o.run.slam.validate();
  fs::create_directories(args.output);
  // Ctrl-C (SIGINT) or SIGTERM ends the input early: the frames read so far are mapped and
  // written as usual, with a warning.
  o.run.stop = &stopOnSignals();
  // The stream a server would send, recorded for Foxglove (map.mcap).
  foxglove::McapRecorder recorder(fs::path(args.output) / "map.mcap.partial");
  stream::StreamPublisher publisher(
      [&recorder](const proto::ServerMessage& m) { recorder.record(m, foxglove::nowNs()); });
  const auto progress = frameProgress("semap map", args.quiet);
  const pipeline::MappingResult result =
      pipeline::runMapping(o, makeSessionSegmenter(o), &publisher, [&](int read, int total) {
        publisher.progress(read, total);
        progress(read, total);
      });
  if (!args.quiet) std::cerr << "\n";
  reportCalibration("semap map", result.slam);

  const MapOutputs out = writeMapOutputs(result, o, args.output);
  const auto state =
      o.run.stop->load() ? proto::SessionStatus::INTERRUPTED : proto::SessionStatus::DONE;
  recorder.finish(publisher.statusMessage(state, "", out.warnings()),
                  fs::path(args.output) / "map.mcap");
  if (!args.quiet) std::cerr << out.table;
  std::cout << out.summary.dump(2) << std::endl;
  return kExitOk;
}

}  // namespace

Command addMapCommand(CLI::App& root) {
  auto args = std::make_shared<MapArgs>();
  CLI::App* app = root.add_subcommand(
      "map", "Map a video or image folder offline: SLAM, segmentation, fusion, CRF, exports");
  addVersionFlag(*app);
  // Options from a file first, at parse time: the flags given with it override its values.
  addOptionsFileFlags(*app, args->mapping, args->print_options,
                      ", or a report.json (its \"options\"), to repeat that run");
  app->add_option("input", args->mapping.run.input,
                  "Video file, image folder, TUM RGB-D folder or synthetic sequence");
  app->add_option("--calib", args->mapping.run.calibration,
                  "Calibration: a calib.json file, a preset (tum-fr1, tum-fr2, tum-fr3) or "
                  "'self' (estimate it from the video); default: calib.json beside the input, "
                  "else self-calibration, else a 60-degree field of view");
  app->add_option("-o,--output", args->output, "Output directory (created)");
  auto* model = app->add_option("--model", args->mapping.model,
                                "Segmentation model (name or manifest); default: the simulated "
                                "CNN for a synthetic sequence, else " +
                                    std::string(semantics::kDefaultModel));
  app->add_flag("--simulated", args->mapping.simulated, "The simulated CNN (needs INPUT/labels)")
      ->excludes(model);
  app->add_option("--classes", args->mapping.classes, "Class set (name or JSON file)");
  app->add_option("--crf", args->mapping.crf,
                  "When the CRF runs: at the end (the paper), also every --crf-every keyframes "
                  "while mapping, or never")
      ->transform(enumNames(pipeline::kCrfScheduleNames))
      ->default_str("final");
  app->add_option("--crf-every", args->mapping.crf_every, "Keyframes between periodic CRF runs")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_option("--crf-region", args->mapping.periodic_crf_scope,
                  "What a periodic CRF run covers: the region of the new points, or the whole map")
      ->transform(enumNames(pipeline::kCrfScopeNames))
      ->default_str("changed");
  app->add_option("--fusion-history", args->mapping.fusion_history,
                  "Earlier keyframes whose scores are fused into a new keyframe's points")
      ->check(CLI::NonNegativeNumber);
  app->add_option_function<std::string>("--crf-options",
                                        loadingOption("--crf-options",
                                                      [args](const std::string& file) {
                                                        args->mapping.crf_options =
                                                            gpu::crf::CrfOptions::fromFile(file);
                                                      }),
                                        "CRF options as JSON (docs/cli.md)");
  app->add_option("--max-frames", args->mapping.run.max_frames,
                  "Stop after this many frames (0 = all)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--device", args->mapping.device, "Vulkan device: an index or part of its name");
  app->add_option("--motion-views", args->mapping.motion_views,
                  "Earlier keyframes each keyframe's points are checked against for motion "
                  "(0: every point static)")
      ->check(CLI::Range(0, 16));
  app->add_option("--motion-radius", args->mapping.motion.radius,
                  "Pixels around a point's projection the motion check searches")
      ->check(CLI::Range(0, 8));
  app->add_option("--motion-sigmas", args->mapping.motion.sigmas,
                  "The motion check's agreement tolerance, in standard deviations")
      ->check(CLI::PositiveNumber);
  app->add_option("--gt", args->mapping.ground_truth,
                  "Ground-truth label images named as the input's frames, for eval.json "
                  "(default: INPUT/labels where it exists)")
      ->check(CLI::ExistingDirectory);
  app->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  app->parse_complete_callback([args] {
    if (args->print_options) return;
    if (args->mapping.run.input.empty()) throw CLI::RequiredError("input (or --options)");
    if (args->output.empty()) throw CLI::RequiredError("--output");
  });
  return {"map", app, [args] { return runMapCommand(*args); }};
}

}  // namespace semap::app

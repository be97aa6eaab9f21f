// `semap map`: the offline main job. SLAM, segmentation of the keyframes, fusion and the CRF
// (pipeline/mapping_session.h), then the files other tools read: map.ply (binary: x y z,
// red green blue, label, confidence, crf_label, crf_confidence, keyframe, dynamic; the class names
// in the header), map.drc (the same points in Draco), keyframes.json and keyframes/*.png (for
// `semap eval map`), trajectory.txt and keyframes.txt (TUM),
// points.ply (the SLAM points alone), report.json, and — where the input has ground-truth labels —
// eval.json with the table on stdout.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/command.h"
#include "app/map_outputs.h"
#include "pipeline/mapping_session.h"
#include "semantics/model_manifest.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

struct MapArgs {
  pipeline::MappingOptions mapping;
  std::string crf = "final";
  std::string crf_region = "changed";
  std::string crf_options_file;
  std::string output;
  bool quiet = false;
};

int runMapCommand(MapArgs args) {
  pipeline::MappingOptions& o = args.mapping;
  o.crf = pipeline::crfScheduleFromName(args.crf);
  o.periodic_crf_scope = args.crf_region == "whole" ? map::GpuSemanticMap::CrfScope::WholeMap
                                                    : map::GpuSemanticMap::CrfScope::NewRegion;
  if (!args.crf_options_file.empty())
    o.crf_options = gpu::crf::CrfOptions::fromFile(args.crf_options_file);
  o.run.slam.validate();
  fs::create_directories(args.output);
  // Ctrl-C (SIGINT) or SIGTERM ends the input early: the frames read so far are mapped and
  // written as usual, with a warning.
  o.run.stop = &stopOnSignals();
  const pipeline::MappingResult result =
      pipeline::runMapping(o, nullptr, frameProgress("semap map", args.quiet));
  if (!args.quiet) std::cerr << "\n";
  if (result.slam.calibration.assumed)
    std::cerr << "semap map: WARNING: no calibration given or found; "
              << result.slam.calibration.source << ". Give --calib for a consistent map.\n";

  const MapOutputs out = writeMapOutputs(result, o, args.crf, args.output);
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
                                    std::string(semantics::kDefaultModel));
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
  app->add_option("--crf-region", args->crf_region,
                  "What a periodic CRF run covers: the region of the new points, or the whole map")
      ->capture_default_str()
      ->check(CLI::IsMember({"changed", "whole"}));
  app->add_option("--fusion-history", args->mapping.fusion_history,
                  "Earlier keyframes whose scores are fused into a new keyframe's points")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--crf-options", args->crf_options_file, "CRF options as JSON (see README)");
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
  return {"map", app, [args] { return runMapCommand(*args); }};
}

}  // namespace semap::app

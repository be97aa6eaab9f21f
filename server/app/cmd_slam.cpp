// `semap slam`: monocular semi-dense SLAM alone, writing what evaluation tools read:
// trajectory.txt and keyframes.txt (TUM, world_from_camera), points.ply (keyframe points in
// the world frame with colour) and report.json (options, per-frame states, timings).
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "app/slam_outputs.h"
#include "slam/slam_runner.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

struct SlamArgs {
  slam::SlamRunOptions run;
  std::string output;
  bool no_loop_closure = false;
  bool quiet = false;
  bool print_options = false;
};

int runSlamCommand(SlamArgs args) {
  if (args.print_options) {
    std::cout << args.run.slam.toJson().dump(2) << std::endl;
    return kExitOk;
  }
  if (args.no_loop_closure) args.run.slam.optimiser.loop_closure = false;
  args.run.slam.validate();
  fs::create_directories(args.output);
  const slam::SlamRun run = slam::runSlam(args.run, frameProgress("semap slam", args.quiet));
  if (!args.quiet) std::cerr << "\n";
  reportCalibration("semap slam", run);
  const nlohmann::json report = writeSlamOutputs(run, args.run.slam, args.output);
  std::cout << nlohmann::json{{"output", args.output},         {"frames", report["frames"]},
                              {"tracked", report["tracked"]},  {"keyframes", report["keyframes"]},
                              {"points", report["points"]},    {"states", report["state_counts"]},
                              {"warnings", report["warnings"]}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

}  // namespace

Command addSlamCommand(CLI::App& root) {
  auto args = std::make_shared<SlamArgs>();
  CLI::App* app = root.add_subcommand(
      "slam", "Run monocular semi-dense SLAM only: trajectory, keyframes, points");
  addVersionFlag(*app);
  app->add_option("input", args->run.input, "Video file, image folder or TUM RGB-D folder");
  addOptionsFileFlags(*app, args->run.slam, args->print_options,
                      ", or a report.json of `semap slam` (its \"options\"), to repeat that run");
  app->add_option("--calib", args->run.calibration,
                  "Calibration: a calib.json file, a preset (tum-fr1, tum-fr2, tum-fr3) or "
                  "'self' (estimate it from the video); default: calib.json beside the input, "
                  "else self-calibration, else a 60-degree field of view");
  app->add_option("-o,--output", args->output, "Output directory (created)");
  app->add_option("--initialisation", args->run.slam.initialisation,
                  "First keyframe's depth: two-view features, or LSD-SLAM's random depth")
      ->capture_default_str()
      ->check(CLI::IsMember({"features", "random"}));
  app->add_flag("--no-loop-closure", args->no_loop_closure, "Keep only the odometry edges");
  app->add_option("--bundle-window", args->run.slam.optimiser.bundle_window,
                  "Keyframes in the bundle adjustment that places each new one (0 = off: "
                  "faster, more drift)")
      ->capture_default_str()
      ->check(CLI::Range(0, 50));
  app->add_option("--max-frames", args->run.max_frames, "Stop after this many frames (0 = all)")
      ->check(CLI::NonNegativeNumber);
  app->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  app->parse_complete_callback([args] {
    if (args->print_options) return;
    if (args->run.input.empty()) throw CLI::RequiredError("input");
    if (args->output.empty()) throw CLI::RequiredError("--output");
  });
  return {"slam", app, [args] { return runSlamCommand(*args); }};
}

}  // namespace semap::app

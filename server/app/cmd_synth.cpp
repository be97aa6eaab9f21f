// `semap synth`: renders a synthetic sequence with ground truth (TUM RGB-D layout).
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "app/command.h"
#include "synth/sequence_writer.h"
#include "synth/trajectory.h"

namespace semap::app {
namespace {

struct SynthArgs {
  synth::SequenceOptions sequence;  // its camera: 640 x 480, fx = 525 (the TUM cameras')
  std::string output;
  // Given, they make a centred camera of their own, the rest from the options' camera.
  std::optional<int> width, height;
  std::optional<double> fov_deg;   // horizontal
  std::vector<double> distortion;  // k1 [k2 [p1 p2 [k3]]], OpenCV's order; empty = keep
  bool print_options = false;
  bool quiet = false;
};

int runSynth(SynthArgs args) {
  PinholeCamera& camera = args.sequence.camera;
  if (args.width || args.height || args.fov_deg)
    camera = PinholeCamera::fromFieldOfView(args.width.value_or(camera.width),
                                            args.height.value_or(camera.height),
                                            args.fov_deg.value_or(camera.horizontalFieldOfView()));
  if (!args.distortion.empty()) {
    camera.distortion = {};
    std::copy(args.distortion.begin(), args.distortion.end(), camera.distortion.begin());
  }
  if (args.print_options) {
    std::cout << args.sequence.toJson().dump(2) << std::endl;
    return kExitOk;
  }
  const auto summary = synth::writeSequence(args.sequence, args.output, [&](int done, int total) {
    if (!args.quiet && (done % 25 == 0 || done == total))
      std::cerr << "\rsemap synth: " << done << "/" << total << " frames" << std::flush;
  });
  if (!args.quiet) std::cerr << "\n";
  std::cout << nlohmann::json{{"output", args.output},
                              {"frames", summary.frames},
                              {"video", summary.video_file},
                              {"video_codec", summary.video_codec},
                              {"trajectory_length_m", summary.trajectory_length_m},
                              {"seconds", summary.seconds}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

}  // namespace

Command addSynthCommand(CLI::App& root) {
  auto args = std::make_shared<SynthArgs>();
  synth::SequenceOptions& s = args->sequence;
  CLI::App* app = root.add_subcommand(
      "synth", "Render a synthetic sequence with ground truth (TUM RGB-D layout)");
  addVersionFlag(*app);
  addOptionsFileFlags(*app, args->sequence, args->print_options,
                      ", or a sequence.json (its \"options\"), to render that sequence again");
  app->add_option("-o,--output", args->output, "Output directory (created; must be empty)");
  app->add_option("--scene", s.scene, "Scene")
      ->capture_default_str()
      ->check(CLI::IsMember({"indoor", "outdoor", "board", "charuco"}));
  app->add_option("--trajectory", s.trajectory, "Camera motion")
      ->capture_default_str()
      ->check(CLI::IsMember(synth::trajectoryNames()));
  app->add_option("--frames", s.frames, "Number of frames (30 per second)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1'000'000));
  app->add_option("--seed", s.seed, "Seed: scene layout, textures, hand jitter")
      ->capture_default_str();
  app->add_option("--width", args->width, "Image width, pixels")
      ->default_str(std::to_string(s.camera.width))
      ->check(CLI::Range(16, 8192));
  app->add_option("--height", args->height, "Image height, pixels")
      ->default_str(std::to_string(s.camera.height))
      ->check(CLI::Range(16, 8192));
  app->add_option("--fov", args->fov_deg, "Horizontal field of view, degrees")
      ->default_str(CLI::detail::to_string(std::round(s.camera.horizontalFieldOfView() * 10) / 10))
      ->check(CLI::Range(10.0, 150.0));
  app->add_option("--distortion", args->distortion,
                  "Lens distortion, OpenCV's coefficients k1[,k2[,p1,p2[,k3]]] (written to "
                  "calib.json); the field of view is the pinhole's, without distortion")
      ->delimiter(',')
      ->expected(1, 5);
  app->add_flag("--traffic", s.traffic,
                "Moving cars, people and a cyclist, with motion/*.png masks (outdoor scene)");
  app->add_flag("--exposure-change", s.exposure_change, "Vary exposure between frames (+-20 %)");
  app->add_flag("!--no-video", s.write_video, "Do not write video.mp4 / video.avi");
  app->add_option("--scores-every", s.scores_every,
                  "Write simulated CNN scores (scores/*.npy) every K frames; 0 = never")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app->add_option("--cnn-accuracy", s.cnn.accuracy, "Simulated CNN's single-frame pixel accuracy")
      ->capture_default_str()
      ->check(CLI::Range(0.06, 0.99));
  app->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  app->parse_complete_callback([args] {
    if (!args->print_options && args->output.empty()) throw CLI::RequiredError("--output");
  });
  return {"synth", app, [args] { return runSynth(*args); }};
}

}  // namespace semap::app

// `semap synth`: renders a synthetic sequence with ground truth (TUM RGB-D layout).
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "synth/sequence_writer.h"
#include "synth/trajectory.h"

namespace semap::app {
namespace {

struct SynthArgs {
  synth::SequenceOptions sequence;
  std::string output;
  int width = 640;
  int height = 480;
  double fov_deg = 62.7;  // horizontal; with 640 px this is fx = 525, the TUM cameras' value
  bool quiet = false;
};

int runSynth(SynthArgs args) {
  args.sequence.camera = PinholeCamera::fromFieldOfView(args.width, args.height, args.fov_deg);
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
  app->add_option("-o,--output", args->output, "Output directory (created; must be empty)")
      ->required();
  app->add_option("--scene", s.scene, "Scene")
      ->capture_default_str()
      ->check(CLI::IsMember({"indoor", "outdoor"}));
  app->add_option("--trajectory", s.trajectory, "Camera motion")
      ->capture_default_str()
      ->check(CLI::IsMember(synth::trajectoryNames()));
  app->add_option("--frames", s.frames, "Number of frames (30 per second)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1'000'000));
  app->add_option("--seed", s.seed, "Seed: scene layout, textures, hand jitter")
      ->capture_default_str();
  app->add_option("--width", args->width, "Image width, pixels")
      ->capture_default_str()
      ->check(CLI::Range(16, 8192));
  app->add_option("--height", args->height, "Image height, pixels")
      ->capture_default_str()
      ->check(CLI::Range(16, 8192));
  app->add_option("--fov", args->fov_deg, "Horizontal field of view, degrees")
      ->capture_default_str()
      ->check(CLI::Range(10.0, 150.0));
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
  return {"synth", app, [args] { return runSynth(*args); }};
}

}  // namespace semap::app

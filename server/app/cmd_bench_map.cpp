// `semap bench map INPUT`: the mapping pipeline end to end (SLAM, keyframe segmentation,
// fusion, the final CRF) in frames per second, with each stage's figures, against SLAM alone
// on the same input in the same process (the reference run). docs/architecture.md §12's budget: a
// 640x480 synthetic sequence with the simulated CNN at >= 15 frames/s on this machine.
#include <chrono>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "app/map_outputs.h"
#include "app/session_segmenter.h"
#include "pipeline/mapping_session.h"

namespace semap::app {
namespace {

using Clock = std::chrono::steady_clock;

struct MapBenchOptions {
  pipeline::MappingOptions mapping;
  std::string crf = "final";
};

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

int benchMap(MapBenchOptions o) {
  o.mapping.crf = pipeline::crfScheduleFromName(o.crf);
  const Clock::time_point slam_start = Clock::now();
  const slam::SlamRun slam_only = slam::runSlam(o.mapping.run);
  const double slam_s = secondsSince(slam_start);
  const Clock::time_point map_start = Clock::now();
  const pipeline::MappingResult r =
      pipeline::runMapping(o.mapping, makeSessionSegmenter(o.mapping));
  const double map_s = secondsSince(map_start);
  const int frames = r.slam.frames_read;
  const double map_fps = map_s > 0 ? frames / map_s : 0.0;
  const double slam_fps = slam_s > 0 ? slam_only.frames_read / slam_s : 0.0;
  const int keyframes = r.keyframes_segmented;
  std::cout << nlohmann::json{
                   {"benchmark", "map"},
                   {"input", r.slam.source},
                   {"width", r.slam.camera.width},
                   {"height", r.slam.camera.height},
                   {"frames", frames},
                   {"keyframes", keyframes},
                   {"map_points", r.points.size()},
                   {"segmenter", r.segmenter},
                   {"end_to_end_fps", map_fps},
                   {"end_to_end_s", map_s},
                   {"slam_alone_fps", slam_fps},
                   {"ratio_to_slam_alone", slam_fps > 0 ? map_fps / slam_fps : 0.0},
                   {"segmentation_ms_per_keyframe", r.segmentation.mean()},
                   {"fusion_ms_per_keyframe", r.fusion.mean()},
                   {"latency", stageLatencies(r)},
                   {"crf_ms", r.crf.total_ms},
                   {"crf_graph_ms", r.crf.graph_ms},
                   {"crf_iterations_ms", r.crf.iterations_ms},
                   {"budget_fps", 15},
               }
                   .dump(2)
            << std::endl;
  return kExitOk;
}

}  // namespace

Command addMapBench(CLI::App& bench) {
  auto o = std::make_shared<MapBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "map", "Frames per second of the whole mapping pipeline, against SLAM alone");
  addVersionFlag(*app);
  app->add_option("input", o->mapping.run.input, "Video file, image folder or synthetic sequence")
      ->required();
  app->add_option("--calib", o->mapping.run.calibration, "Calibration file or preset");
  app->add_option("--model", o->mapping.model, "Segmentation model (as `semap map`)");
  app->add_option("--crf", o->crf, "When the CRF runs")
      ->capture_default_str()
      ->check(CLI::IsMember({"final", "off"}));
  app->add_option("--max-frames", o->mapping.run.max_frames, "Frames (0 = all)")
      ->check(CLI::NonNegativeNumber);
  return {"bench map", app, [o] { return benchMap(*o); }};
}

}  // namespace semap::app

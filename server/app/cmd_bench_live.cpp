// `semap bench live`: live mapping's latencies (docs/architecture.md §12). A real server on
// loopback in this process; a synthetic drive rendered at 640x480 is streamed into it through
// /api/v1/live as a camera would send it: at --fps in real time, then at --overload-fps (faster
// than the worker tracks). Each run reports, measured on the client's clock, capture -> tracked
// pose and capture -> keyframe in the map (median and 95th percentile), the server's own
// estimates, the frames sent, tracked and dropped, and the trajectory's ATE against the drive's
// ground truth (frames matched by their sequence numbers through the session's recording).
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "app/command.h"
#include "app/live_client.h"
#include "app/loopback_server.h"
#include "eval/trajectory_error.h"
#include "eval/trajectory_io.h"
#include "slam/frame_source.h"
#include "synth/sequence_writer.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

struct LiveBenchOptions {  // not JSON: one command's flags
  int frames = 225;
  int width = 640, height = 480;
  double fps = 15;
  double overload_fps = 60;  // 0: no overload run
  std::string data_dir;      // empty: a temporary one
};

// The session's trajectory against the drive's truth, restamped with the capture times the
// recording index gives each sequence frame.
nlohmann::json liveTrajectoryError(const fs::path& session, const fs::path& sequence) {
  const std::vector<eval::TimedPose> truth = eval::readTumTrajectory(sequence / "groundtruth.txt");
  std::vector<eval::TimedPose> restamped;
  std::ifstream index(session / "live.avi.txt");
  std::string line;
  while (std::getline(index, line)) {
    if (line.empty() || line.front() == '#') continue;
    std::istringstream fields(line);
    int recorded = 0;
    double capture = 0;
    size_t frame = 0;
    fields >> recorded >> capture >> frame;
    if (frame < truth.size()) restamped.push_back({capture, truth[frame].world_from_camera});
  }
  const std::vector<eval::TimedPose> estimate =
      eval::readTumTrajectory(session / "map" / "trajectory.txt");
  const eval::TrajectoryError e = eval::evaluateTrajectory(estimate, restamped, {.max_dt_s = 1e-4});
  return {{"ate_rmse_m", e.ate_rmse_m},
          {"ate_percent_of_path",
           e.ground_truth_length_m > 0 ? 100 * e.ate_rmse_m / e.ground_truth_length_m : 0.0},
          {"pairs", e.pairs}};
}

nlohmann::json latencyJson(const LatencySamples& s) {
  return {{"median_ms", s.percentile(50)}, {"p95_ms", s.percentile(95)}, {"count", s.count()}};
}

// Streams the drive's frames at `fps` in real time and waits for the session to finish.
nlohmann::json streamDrive(LoopbackServer& server, const fs::path& sequence, double fps,
                           const std::string& calibration) {
  LiveClientOptions o;
  o.server = {"127.0.0.1", std::to_string(server.port()), ""};
  const std::unique_ptr<slam::FrameSource> frames = slam::openFrameSource(sequence);
  const cv::Size size = frames->frameSize();
  o.start.set_name("bench live " + std::to_string(static_cast<int>(fps)) + " fps");
  o.start.set_width(static_cast<uint32_t>(size.width));
  o.start.set_height(static_cast<uint32_t>(size.height));
  o.start.set_calibration(calibration);
  o.start.set_fps(fps);
  o.start.set_crf("off");  // the final CRF is not live mapping's latency
  LiveClient client(o);
  const auto start = std::chrono::steady_clock::now();
  int sent = 0;
  while (std::optional<slam::InputFrame> f = frames->next()) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              std::chrono::duration<double>(sent / fps)));
    if (!client.send(f->image, unixSeconds())) break;
    ++sent;
  }
  const LiveReport r = client.finish(600);
  nlohmann::json out = {{"fps", fps},
                        {"frames_sent", r.frames_sent},
                        {"frames_tracked", r.frames_tracked},
                        {"frames_dropped", r.status.frames_dropped()},
                        {"keyframes", r.status.keyframes()},
                        {"provisional_chunks", r.provisional_chunks},
                        {"tracking_at_the_end", r.status.tracking()},
                        {"state", proto::SessionStatus::State_Name(r.status.state())},
                        {"capture_to_pose", latencyJson(r.pose)},
                        {"capture_to_keyframe", latencyJson(r.keyframe)},
                        {"capture_to_fused", latencyJson(r.fused)},
                        {"server_estimate", serverLatencies(r.status)}};
  if (!r.error.empty()) out["error"] = r.error;
  if (r.status.state() == proto::SessionStatus::DONE)
    out["trajectory"] = liveTrajectoryError(server.sessionDir(r.session_id), sequence);
  return out;
}

int benchLive(const LiveBenchOptions& o) {
  const fs::path data = o.data_dir.empty() ? fs::temp_directory_path() /
                                                 ("semap-bench-live-" + std::to_string(::getpid()))
                                           : fs::path(o.data_dir);
  fs::remove_all(data);
  synth::SequenceOptions sequence;
  sequence.scene = "outdoor";
  sequence.trajectory = "driving";
  sequence.frames = o.frames;
  sequence.write_video = false;
  sequence.camera = PinholeCamera::fromFieldOfView(o.width, o.height, 62.7);
  synth::writeSequence(sequence, data / "drive");
  std::ifstream calib_in(data / "drive" / "calib.json");
  const std::string calibration((std::istreambuf_iterator<char>(calib_in)), {});

  nlohmann::json runs = nlohmann::json::array();
  {
    LoopbackServer server(data / "server");
    runs.push_back(streamDrive(server, data / "drive", o.fps, calibration));
    if (o.overload_fps > 0)
      runs.push_back(streamDrive(server, data / "drive", o.overload_fps, calibration));
  }
  std::cout << nlohmann::json{{"benchmark", "live"},
                              {"frames", o.frames},
                              {"size", std::to_string(o.width) + "x" + std::to_string(o.height)},
                              {"budget",
                               {{"capture_to_pose_median_ms", 150},
                                {"capture_to_keyframe_median_ms", 1500}}},
                              {"runs", runs}}
                   .dump(2)
            << std::endl;
  if (o.data_dir.empty()) fs::remove_all(data);
  for (const nlohmann::json& run : runs)
    if (run.value("state", "") != "DONE") return kExitFailure;
  return kExitOk;
}

}  // namespace

Command addLiveBench(CLI::App& bench) {
  auto o = std::make_shared<LiveBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "live", "Latency of live mapping: a synthetic drive streamed in through /api/v1/live");
  addVersionFlag(*app);
  app->add_option("--frames", o->frames, "Frames of the drive")
      ->capture_default_str()
      ->check(CLI::Range(30, 100000));
  app->add_option("--width", o->width, "Frame width")->capture_default_str();
  app->add_option("--height", o->height, "Frame height")->capture_default_str();
  app->add_option("--fps", o->fps, "The camera's rate")->capture_default_str();
  app->add_option("--overload-fps", o->overload_fps,
                  "A second run this fast, to see drops counted (0: none)")
      ->capture_default_str();
  app->add_option("--data", o->data_dir, "Data directory to use (default: a temporary one)");
  return {"bench live", app, [o] { return benchLive(*o); }};
}

}  // namespace semap::app

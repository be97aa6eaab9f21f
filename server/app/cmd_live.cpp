// `semap live --server URL --camera SOURCE`: a camera streams into a running server and the
// semantic map streams back (docs/architecture.md §10). SOURCE is a V4L2 device (/dev/video0 or
// its number), a network stream (rtsp://, http://) or a video file or image folder, which is
// sent at its own frame rate (--speed scales it). The frames go as JPEG with their capture
// times; at the end (the source ends, or Ctrl-C) the client sends LiveEnd, waits for the
// session to finish and prints a JSON summary: the session, frames sent, tracked and dropped,
// and the latencies from capture to a tracked pose and to a keyframe in the map.
#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "app/command.h"
#include "app/live_client.h"
#include "core/calibration.h"
#include "core/log.h"
#include "core/media.h"
#include "service/api_paths.h"
#include "slam/frame_source.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

struct LiveArgs {
  std::string server = "http://127.0.0.1:8080";
  std::string camera;
  std::string
      calibration;  // preset or calib.json; empty: SOURCE's folder's calib.json, else assumed
  std::string name, model, classes, crf, token;
  double speed = 1;  // a file's pace against its own timestamps
  int max_frames = 0;
  double finish_timeout_s = 600;
  int jpeg_quality = 95;
  bool quiet = false;
};

// Frames from a device or stream as they come, or from a file at its own pace.
class CameraFeed {
 public:
  explicit CameraFeed(const std::string& source, double speed) : speed_(speed) {
    if (isCamera(source)) {
      openCamera(source);
    } else {
      openFile(source);
    }
  }

  cv::Size size() const { return size_; }
  double fps() const { return fps_ > 0 && fps_ < 240 ? fps_ : 0; }

  // The next frame, when it is due; nullopt at the end.
  std::optional<cv::Mat> next() {
    if (!file_) {
      cv::Mat image;
      if (!capture_->read(image) || image.empty()) return std::nullopt;
      return image;
    }
    std::optional<slam::InputFrame> f;
    if (!ahead_.empty()) {
      f = std::move(ahead_.front());
      ahead_.pop_front();
    } else {
      f = file_->next();
    }
    if (!f) return std::nullopt;
    const auto now = std::chrono::steady_clock::now();
    if (!started_) start_ = now, first_t_ = f->timestamp, started_ = true;
    const auto due =
        start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                     std::chrono::duration<double>((f->timestamp - first_t_) / speed_));
    if (due > now) std::this_thread::sleep_until(due);
    return std::move(f->image);
  }

 private:
  // A V4L2 device (/dev/videoN or its number) or a network stream: frames as they come.
  static bool isCamera(const std::string& source) {
    const bool number =
        !source.empty() && source.find_first_not_of("0123456789") == std::string::npos;
    return number || source.starts_with("/dev/") || source.find("://") != std::string::npos;
  }

  void openCamera(const std::string& source) {
    capture_ = source.find("://") != std::string::npos ? media::openVideo(source, cv::CAP_FFMPEG)
               : source.starts_with("/dev/")           ? media::openVideo(source, cv::CAP_V4L2)
                                             : media::openCamera(std::stoi(source), cv::CAP_V4L2);
    if (!capture_) throw std::runtime_error("camera '" + source + "': cannot be opened");
    size_ = {static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_WIDTH)),
             static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_HEIGHT))};
    fps_ = capture_->get(cv::CAP_PROP_FPS);
  }

  void openFile(const std::string& source) {
    file_ = slam::openFrameSource(source);
    size_ = file_->frameSize();
    // Its rate, for the recording: from its first two frames (kept for next()).
    for (int i = 0; i < 2; ++i)
      if (std::optional<slam::InputFrame> f = file_->next()) ahead_.push_back(std::move(*f));
    if (ahead_.size() == 2 && ahead_[1].timestamp > ahead_[0].timestamp)
      fps_ = 1.0 / (ahead_[1].timestamp - ahead_[0].timestamp);
  }

  double speed_;
  std::unique_ptr<media::VideoReader> capture_;  // a camera or stream; null for a file
  std::unique_ptr<slam::FrameSource> file_;
  cv::Size size_;
  std::deque<slam::InputFrame> ahead_;  // a file's frames read to learn its rate
  double fps_ = 0;
  bool started_ = false;
  std::chrono::steady_clock::time_point start_;
  double first_t_ = 0;
};

// The LiveStart's calibration: a preset's name, or a calib.json's text.
std::string calibrationText(const std::string& given, const std::string& camera) {
  std::string file = given;
  if (given.empty()) {
    const fs::path folder =
        fs::is_directory(camera) ? fs::path(camera) : fs::path(camera).parent_path();
    if (!fs::exists(folder / "calib.json")) return "";
    file = (folder / "calib.json").string();
  } else if (!fs::exists(given)) {
    return given;  // a preset; the server checks the name
  }
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw std::runtime_error("cannot read the calibration " + file);
  return text.str();
}

nlohmann::json summary(const LiveReport& r, const ServerAddress& server) {
  const std::string base = "http://" + server.host + ":" + server.port + server.prefix;
  return {
      {"session", r.session_id},
      {"state", proto::SessionStatus::State_Name(r.status.state())},
      {"error", r.error},
      {"frames_sent", r.frames_sent},
      {"frames_tracked", r.frames_tracked},
      {"frames_dropped", r.status.frames_dropped()},
      {"frames_dropped_before_sending", r.frames_dropped_here},
      {"keyframes", r.status.keyframes()},
      {"provisional_chunks", r.provisional_chunks},
      {"points", r.status.points()},
      {"latency_ms",
       {{"pose", r.pose.toJson()}, {"keyframe", r.keyframe.toJson()}, {"fused", r.fused.toJson()}}},
      {"server_latency_ms", serverLatencies(r.status)},
      {"map", base + service::sessionFilePath(r.session_id, "map.ply")}};
}

void showProgress(const LiveReport& r) {
  std::cerr << "\rlive: " << r.frames_sent << " sent, " << r.frames_tracked << " tracked, "
            << r.status.frames_dropped() << " dropped, " << r.status.keyframes() << " keyframes, "
            << "pose latency " << static_cast<int>(r.pose.percentile(50)) << " ms   " << std::flush;
}

int runLive(const LiveArgs& args) {
  const std::atomic<bool>& stop = stopOnSignals();
  CameraFeed feed(args.camera, args.speed);
  LiveClientOptions o;
  o.server = ServerAddress::parse(args.server);
  o.token =
      args.token.empty() && std::getenv("SEMAP_TOKEN") ? std::getenv("SEMAP_TOKEN") : args.token;
  o.start.set_name(args.name.empty() ? "live " + fs::path(args.camera).filename().string()
                                     : args.name);
  o.start.set_width(static_cast<uint32_t>(feed.size().width));
  o.start.set_height(static_cast<uint32_t>(feed.size().height));
  o.start.set_calibration(calibrationText(args.calibration, args.camera));
  o.start.set_model(args.model);
  o.start.set_classes(args.classes);
  o.start.set_crf(args.crf);
  o.start.set_fps(feed.fps());
  o.jpeg_quality = args.jpeg_quality;
  LiveClient client(o);
  auto last_progress = std::chrono::steady_clock::now();
  int sent = 0;
  while (!stop && (args.max_frames <= 0 || sent < args.max_frames)) {
    std::optional<cv::Mat> image = feed.next();
    if (!image) break;
    if (!client.send(*image, unixSeconds())) break;
    ++sent;
    if (!args.quiet && std::chrono::steady_clock::now() - last_progress > std::chrono::seconds(1)) {
      showProgress(client.report());
      last_progress = std::chrono::steady_clock::now();
    }
  }
  if (!args.quiet) std::cerr << "\nlive: " << sent << " frames sent; waiting for the map\n";
  const LiveReport report = client.finish(args.finish_timeout_s);
  std::cout << summary(report, o.server).dump(2) << std::endl;
  if (!report.error.empty()) log::error("live", report.error);
  return report.status.state() == proto::SessionStatus::DONE ? kExitOk : kExitFailure;
}

}  // namespace

Command addLiveCommand(CLI::App& root) {
  auto args = std::make_shared<LiveArgs>();
  CLI::App* app = root.add_subcommand(
      "live", "Stream a camera (device, network stream or file) into a server and map it live");
  addVersionFlag(*app);
  app->add_option("--server", args->server, "The server, http://HOST:PORT[/PREFIX]")
      ->capture_default_str();
  app->add_option("--camera", args->camera,
                  "/dev/videoN (or N), rtsp://... or http://..., or a video file or image folder")
      ->required();
  app->add_option("--calib", args->calibration,
                  "Calibration preset or calib.json (default: the file's folder's calib.json)");
  app->add_option("--name", args->name, "The session's name");
  app->add_option("--model", args->model, "Segmentation model (default: the server's)");
  app->add_option("--classes", args->classes, "Class set of the map");
  app->add_option("--crf", args->crf, "CRF schedule: final, periodic or off");
  app->add_option("--token", args->token, "The server's bearer token (or $SEMAP_TOKEN)");
  app->add_option("--speed", args->speed, "A file's pace: 2 sends at twice its frame rate")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app->add_option("--max-frames", args->max_frames, "Stop after this many frames (0: all)");
  app->add_option("--finish-timeout", args->finish_timeout_s,
                  "Seconds to wait for the session to finish after the last frame")
      ->capture_default_str();
  app->add_option("--jpeg-quality", args->jpeg_quality,
                  "JPEG quality of the frames sent (SLAM at low resolution needs a high one)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app->add_flag("--quiet", args->quiet, "No progress on stderr");
  return {"live", app, [args] { return runLive(*args); }};
}

}  // namespace semap::app

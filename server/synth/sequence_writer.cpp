#include "synth/sequence_writer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/json_fields.h"
#include "core/log.h"
#include "core/media.h"
#include "core/paths.h"
#include "synth/trajectory.h"

namespace semap::synth {

namespace fs = std::filesystem;
namespace {

// TUM RGB-D depth images store depth * 5000 in 16 bits: 0.2 mm steps up to 13.1 m.
constexpr double kDepthScale = 5000.0;

void writeText(const fs::path& file, const std::string& text) { writeFileAtomically(file, text); }

void writeImage(const fs::path& file, const cv::Mat& image) {
  if (!media::writeImage(file, image)) throw std::runtime_error("cannot write " + file.string());
}

cv::Mat depthPng(const cv::Mat& depth_m) {
  cv::Mat out(depth_m.size(), CV_16U);
  for (int y = 0; y < depth_m.rows; ++y)
    for (int x = 0; x < depth_m.cols; ++x) {
      const double d = depth_m.at<float>(y, x) * kDepthScale;
      out.at<uint16_t>(y, x) = d > 0 && d <= 65535.0 ? static_cast<uint16_t>(std::lround(d)) : 0;
    }
  return out;
}

// Opens the best video writer this OpenCV build offers.
std::unique_ptr<media::VideoWriter> openVideo(const fs::path& directory, cv::Size size,
                                              SequenceSummary& summary) {
  struct Choice {
    const char* file;
    const char* fourcc;
    const char* codec;
  };
  for (const Choice& c :
       {Choice{"video.mp4", "avc1", "H.264"}, Choice{"video.avi", "MJPG", "MJPG"}}) {
    const std::string f = c.fourcc;
    std::unique_ptr<media::VideoWriter> writer =
        media::openVideoWriter(directory / c.file, cv::CAP_FFMPEG,
                               media::fourcc(f[0], f[1], f[2], f[3]), kFramesPerSecond, size);
    if (writer) {
      summary.video_file = c.file;
      summary.video_codec = c.codec;
      return writer;
    }
    fs::remove(directory / c.file);
  }
  throw std::runtime_error("OpenCV cannot encode a video here (neither H.264 nor MJPG)");
}

}  // namespace

void SequenceOptions::validate() const {
  if (frames < 1) throw std::invalid_argument("synth: frames must be at least 1");
  if (frames > 1'000'000) throw std::invalid_argument("synth: frames must be at most 1000000");
  if (scores_every < 0) throw std::invalid_argument("synth: scores_every must be >= 0");
  camera.validate();
  render.validate();
  cnn.validate();
}

nlohmann::json SequenceOptions::toJson() const { return json_fields::toJson(*this); }

SequenceOptions SequenceOptions::fromJson(const nlohmann::json& json) {
  return json_fields::validatedFromJson<SequenceOptions>(json);
}

SequenceOptions SequenceOptions::fromFile(const std::filesystem::path& file) {
  return json_fields::fromOptionsOrReportFile(file, fromJson);
}

namespace {

void createDirectories(const fs::path& directory, bool traffic, bool scores) {
  std::error_code ec;
  if (fs::exists(directory, ec) && !fs::is_empty(directory, ec))
    throw std::invalid_argument("output directory " + directory.string() + " is not empty");
  std::vector<std::string> subs = {"rgb", "depth", "labels"};
  if (traffic) subs.push_back("motion");
  if (scores) subs.push_back("scores");
  for (const std::string& sub : subs) {
    fs::create_directories(directory / sub, ec);
    if (ec)
      throw std::runtime_error("cannot create " + (directory / sub).string() + ": " + ec.message());
  }
}

// Renders frame `i`: the movers displaced to their place at that moment, when there are any.
RenderedFrame renderFrame(const Scene& scene, int i, const PinholeCamera& camera, const SE3& pose,
                          const RenderOptions& options) {
  if (!scene.hasTraffic()) return render(scene, camera, pose, options);
  return render(scene.at(i / kFramesPerSecond), camera, pose, options);
}

// The simulated CNN, calibrated on up to five frames spread over the sequence.
std::unique_ptr<SimulatedCnn> calibratedCnn(const SequenceOptions& options, const Scene& scene,
                                            const std::vector<SE3>& poses) {
  std::vector<cv::Mat> calibration;
  const int samples = std::min(options.frames, 5);
  RenderOptions labels_only = options.render;
  labels_only.supersampling = 1;
  for (int k = 0; k < samples; ++k) {
    const int frame = k * (options.frames - 1) / std::max(1, samples - 1);
    calibration.push_back(
        renderFrame(scene, frame, options.camera, poses[frame], labels_only).label);
  }
  return std::make_unique<SimulatedCnn>(scene.classes, options.cnn, calibration);
}

// rgb.txt, depth.txt and groundtruth.txt, a line per frame.
class TumIndex {
 public:
  TumIndex() {
    rgb_ << "# color images\n# synthetic sequence by semap\n# timestamp filename\n";
    depth_ << "# depth maps (5000 per metre)\n# synthetic sequence by semap\n"
           << "# timestamp filename\n";
    groundtruth_ << "# ground truth trajectory, world_from_camera\n"
                 << "# synthetic sequence by semap\n# timestamp tx ty tz qx qy qz qw\n"
                 << std::fixed << std::setprecision(9);
  }
  void add(int i, const std::string& name, const SE3& pose) {
    char stamp[32];
    std::snprintf(stamp, sizeof stamp, "%.6f", i / kFramesPerSecond);
    rgb_ << stamp << " rgb/" << name << ".png\n";
    depth_ << stamp << " depth/" << name << ".png\n";
    const Eigen::Vector3d& p = pose.translation();
    const Eigen::Quaterniond& q = pose.rotation();
    groundtruth_ << stamp << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' '
                 << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  void write(const fs::path& directory) const {
    writeText(directory / "rgb.txt", rgb_.str());
    writeText(directory / "depth.txt", depth_.str());
    writeText(directory / "groundtruth.txt", groundtruth_.str());
  }

 private:
  std::ostringstream rgb_, depth_, groundtruth_;
};

// sequence.json: how the sequence was made, its movers, the simulated CNN's figures.
nlohmann::json sequenceMetadata(const SequenceOptions& options, const Scene& scene,
                                const SequenceSummary& summary, const SimulatedCnn* cnn) {
  nlohmann::json meta = {{"generator", "semap synth"},
                         {"scene", options.scene},
                         {"trajectory", options.trajectory},
                         {"frames", options.frames},
                         {"fps", kFramesPerSecond},
                         {"seed", options.seed},
                         {"exposure_change", options.exposure_change},
                         {"depth_scale", kDepthScale},
                         {"video", summary.video_file},
                         {"video_codec", summary.video_codec},
                         {"trajectory_length_m", summary.trajectory_length_m},
                         {"traffic", scene.hasTraffic()},
                         // Every option: `semap synth --options sequence.json` renders it again.
                         {"options", options.toJson()}};
  if (scene.hasTraffic()) {
    nlohmann::json movers = nlohmann::json::array();
    for (const Box& box : scene.boxes)
      if (box.moving())
        movers.push_back(
            {{"class", scene.classes.classes[scene.materials[box.face_material[0]].label].name},
             {"start", {box.center.x(), box.center.y(), box.center.z()}},
             {"velocity", {box.velocity.x(), box.velocity.y(), box.velocity.z()}}});
    meta["movers"] = movers;
  }
  if (cnn != nullptr)
    meta["simulated_cnn"] = {
        {"accuracy", options.cnn.accuracy},   {"blob_size_px", options.cnn.blob_size_px},
        {"confusion", options.cnn.confusion}, {"seed", options.cnn.seed},
        {"signal", cnn->signalStrength()},    {"scores_every", options.scores_every}};
  return meta;
}

}  // namespace

SequenceSummary writeSequence(const SequenceOptions& options, const fs::path& directory,
                              const std::function<void(int, int)>& progress) {
  options.validate();
  const auto start = std::chrono::steady_clock::now();
  const Scene scene = sceneByName(options.scene, options.seed, options.traffic);
  const bool traffic = scene.hasTraffic();
  const std::vector<SE3> poses =
      makeTrajectory(scene, options.trajectory, options.frames, options.seed);
  createDirectories(directory, traffic, options.scores_every > 0);

  SequenceSummary summary;
  std::unique_ptr<media::VideoWriter> video;
  if (options.write_video)
    video = openVideo(directory, cv::Size(options.camera.width, options.camera.height), summary);
  std::unique_ptr<SimulatedCnn> cnn;
  if (options.scores_every > 0) cnn = calibratedCnn(options, scene, poses);
  TumIndex index;
  for (int i = 0; i < options.frames; ++i) {
    RenderOptions render_options = options.render;
    if (options.exposure_change)
      render_options.exposure_gain *=
          static_cast<float>(1.0 + 0.2 * std::sin(i / kFramesPerSecond * 1.3));
    const RenderedFrame frame = renderFrame(scene, i, options.camera, poses[i], render_options);
    const std::string name = indexedFrameName(i);
    writeImage(directory / "rgb" / (name + ".png"), frame.rgb);
    writeImage(directory / "depth" / (name + ".png"), depthPng(frame.depth));
    writeImage(directory / "labels" / (name + ".png"), frame.label);
    if (traffic) writeImage(directory / "motion" / (name + ".png"), frame.moving);
    if (video) video->write(frame.rgb);
    if (cnn && i % options.scores_every == 0)
      saveNpy(cnn->predict(frame.label, i), directory / "scores" / (name + ".npy"));
    index.add(i, name, poses[i]);
    if (i > 0)
      summary.trajectory_length_m += (poses[i].translation() - poses[i - 1].translation()).norm();
    if (progress) progress(i + 1, options.frames);
  }
  video.reset();  // finishes the file
  index.write(directory);
  writeText(directory / "calib.json", options.camera.toJson().dump(2) + "\n");
  writeText(directory / "classes.json", scene.classes.toJson().dump(2) + "\n");
  writeText(directory / "sequence.json",
            sequenceMetadata(options, scene, summary, cnn.get()).dump(2) + "\n");
  summary.frames = options.frames;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace semap::synth

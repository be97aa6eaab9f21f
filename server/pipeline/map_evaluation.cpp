#include "pipeline/map_evaluation.h"

#include <cmath>
#include <optional>
#include <stdexcept>

#include "core/media.h"
#include "semantics/segmenter.h"
#include "slam/frame_source.h"

namespace semap::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path labelFile(const fs::path& labels_dir, const std::string& name) {
  return labels_dir / (name + ".png");
}

struct Projection {
  cv::Point pixel;
  float depth = 0;  // along the optical axis
};

// Where `position` projects in `camera` from `frame`, or nullopt outside it.
std::optional<Projection> project(const Eigen::Vector3f& position, const Sim3& camera_from_world,
                                  const PinholeCamera& camera) {
  const Eigen::Vector3d c = camera_from_world * position.cast<double>();
  if (!(c.z() > 1e-6)) return std::nullopt;
  const auto u = static_cast<int>(std::floor(camera.fx * c.x() / c.z() + camera.cx + 0.5));
  const auto v = static_cast<int>(std::floor(camera.fy * c.y() / c.z() + camera.cy + 0.5));
  if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) return std::nullopt;
  return Projection{cv::Point(u, v), static_cast<float>(c.z())};
}

// The nearest point per pixel of `camera` seen from `frame` (-1 where none projects).
cv::Mat nearestPoints(const std::vector<MappedPoint>& points, const EvaluatedFrame& frame,
                      const PinholeCamera& camera) {
  const Sim3 camera_from_world = frame.world_from_camera.inverse();
  cv::Mat depth(camera.height, camera.width, CV_32F, cv::Scalar(0));
  cv::Mat nearest(camera.height, camera.width, CV_32S, cv::Scalar(-1));
  for (size_t i = 0; i < points.size(); ++i) {
    if (points[i].dynamic && points[i].keyframe != frame.keyframe) continue;
    const std::optional<Projection> seen = project(points[i].position, camera_from_world, camera);
    if (!seen) continue;
    float& d = depth.at<float>(seen->pixel);
    if (d == 0 || seen->depth < d) {
      d = seen->depth;
      nearest.at<int>(seen->pixel) = static_cast<int>(i);
    }
  }
  return nearest;
}

constexpr int kNoValue = -1;

// Per point: the value of `dir`/<its keyframe's frame>.png (8-bit, read by `load`, which
// rectifies it) at the pixel the point was made from; kNoValue where that lies outside.
// Throws std::runtime_error naming an image that is missing or not 8-bit.
template <typename Load>
std::vector<int> valuesAtOwnPixels(const std::vector<MappedPoint>& points,
                                   const std::vector<EvaluatedFrame>& frames,
                                   const Rectifier& rectifier, const fs::path& dir, Load load) {
  std::map<int, const EvaluatedFrame*> by_keyframe;
  for (const EvaluatedFrame& f : frames)
    if (f.keyframe >= 0) by_keyframe[f.keyframe] = &f;
  const PinholeCamera& camera = rectifier.outputCamera();
  std::map<int, std::pair<Sim3, cv::Mat>> images;  // by keyframe: camera_from_world, image
  std::vector<int> values(points.size(), kNoValue);
  for (size_t i = 0; i < points.size(); ++i) {
    const MappedPoint& p = points[i];
    auto image = images.find(p.keyframe);
    if (image == images.end()) {
      const auto frame = by_keyframe.find(p.keyframe);
      if (frame == by_keyframe.end())
        throw std::runtime_error("keyframe " + std::to_string(p.keyframe) + " has no frame");
      const fs::path file = labelFile(dir, frame->second->name);
      const cv::Mat raw = media::readImage(file, cv::IMREAD_UNCHANGED);
      if (raw.empty()) throw std::runtime_error("cannot read " + file.string());
      if (raw.type() != CV_8U) throw std::runtime_error(file.string() + ": not an 8-bit image");
      image =
          images
              .emplace(p.keyframe, std::pair{frame->second->world_from_camera.inverse(), load(raw)})
              .first;
    }
    const std::optional<Projection> seen = project(p.position, image->second.first, camera);
    if (seen) values[i] = image->second.second.at<uint8_t>(seen->pixel);
  }
  return values;
}

// Per point: the ground truth at the pixel it was made from in its keyframe (kNoValue where
// that is void), when every keyframe with points has a label image; nullopt otherwise.
std::optional<std::vector<int>> ownTruth(const std::vector<MappedPoint>& points,
                                         const std::vector<EvaluatedFrame>& frames,
                                         const Rectifier& rectifier, const fs::path& labels_dir) {
  std::set<int> keyframes;
  for (const MappedPoint& p : points) keyframes.insert(p.keyframe);
  for (const EvaluatedFrame& f : frames)
    if (f.keyframe >= 0 && keyframes.count(f.keyframe) &&
        !fs::is_regular_file(labelFile(labels_dir, f.name)))
      return std::nullopt;
  return valuesAtOwnPixels(points, frames, rectifier, labels_dir,
                           [&](const cv::Mat& raw) { return rectifier.rectifyLabels(raw, 255); });
}

}  // namespace

nlohmann::json MotionDetection::toJson() const {
  return {{"points", points},   {"moving", moving},         {"flagged", flagged},
          {"correct", correct}, {"precision", precision()}, {"recall", recall()}};
}

MotionDetection evaluateMotion(const std::vector<MappedPoint>& points,
                               const std::vector<EvaluatedFrame>& frames,
                               const Rectifier& rectifier, const fs::path& motion_dir) {
  const std::vector<int> mask =
      valuesAtOwnPixels(points, frames, rectifier, motion_dir,
                        [&](const cv::Mat& raw) { return rectifier.rectifyLabels(raw, 0); });
  MotionDetection d;
  for (size_t i = 0; i < points.size(); ++i) {
    if (mask[i] == kNoValue) continue;
    const bool moving = mask[i] != 0;
    ++d.points;
    d.moving += moving;
    d.flagged += points[i].dynamic;
    d.correct += moving && points[i].dynamic;
  }
  return d;
}

nlohmann::json MapEvaluation::toJson(const ClassSet& classes) const {
  nlohmann::json out = {{"pixels", pixels},
                        {"dynamic_pixels", dynamic_pixels},
                        {"frames", frames},
                        {"keyframes", keyframes},
                        {"single", single.toJson(classes)},
                        {"fused", fused.toJson(classes)},
                        {"crf", crf.toJson(classes)}};
  if (ceiling) out["ceiling"] = ceiling->toJson(classes);
  if (motion) out["motion"] = motion->toJson();
  return out;
}

std::string MapEvaluation::table(const ClassSet& classes) const {
  std::vector<std::pair<const char*, const eval::LabelMetrics*>> layers = {
      {"single", &single}, {"fused", &fused}, {"crf", &crf}};
  if (ceiling) layers.emplace_back("ceiling", &*ceiling);
  std::string out;
  char line[200];
  auto column = [&](const std::string& text) {
    std::snprintf(line, sizeof line, " %16s", text.c_str());
    out += line;
  };
  std::snprintf(line, sizeof line, "%-14s", "accuracy / IoU");
  out += line;
  for (const auto& [name, metrics] : layers) column(name);
  out += "\n";
  auto cell = [](double accuracy, double iou) {
    char text[32];
    std::snprintf(text, sizeof text, "%6.1f%% %6.1f%%", 100 * accuracy, 100 * iou);
    return std::string(text);
  };
  for (size_t c = 0; c < classes.size() && c < single.per_class.size(); ++c) {
    if (!single.present[c]) continue;
    std::snprintf(line, sizeof line, "%-14s", classes.classes[c].name.c_str());
    out += line;
    for (const auto& [name, metrics] : layers)
      column(cell(metrics->per_class[c], metrics->per_class_iou[c]));
    out += "\n";
  }
  auto row = [&](const char* name, double eval::LabelMetrics::*field) {
    std::snprintf(line, sizeof line, "%-14s", name);
    out += line;
    for (const auto& [layer, metrics] : layers) {
      std::snprintf(line, sizeof line, " %16.1f", 100 * (metrics->*field));
      out += line;
    }
    out += "\n";
  };
  row("class average", &eval::LabelMetrics::class_avg);
  row("pixel average", &eval::LabelMetrics::pixel_avg);
  row("mean IoU", &eval::LabelMetrics::miou);
  std::snprintf(line, sizeof line,
                "(%llu map pixels, %llu of dynamic points, in %d frames with ground truth, %d of "
                "them keyframes)\n",
                static_cast<unsigned long long>(pixels),
                static_cast<unsigned long long>(dynamic_pixels), frames, keyframes);
  out += line;
  if (motion) {
    std::snprintf(line, sizeof line,
                  "dynamic points: precision %.1f%%, recall %.1f%% (%llu flagged, %llu of %llu "
                  "points on moving objects)\n",
                  100 * motion->precision(), 100 * motion->recall(),
                  static_cast<unsigned long long>(motion->flagged),
                  static_cast<unsigned long long>(motion->moving),
                  static_cast<unsigned long long>(motion->points));
    out += line;
  }
  return out;
}

std::vector<EvaluatedFrame> evaluatedFrames(const MappingResult& result) {
  const slam::SlamSystem& system = *result.slam.system;
  std::map<int, Sim3> keyframe_pose;
  std::map<int, int> keyframe_at_frame;  // frame index -> keyframe id
  for (const auto& [keyframe, pose] : system.keyframes()) {
    keyframe_pose[keyframe->id] = pose.world_from_keyframe;
    keyframe_at_frame[keyframe->frame->index] = keyframe->id;
  }
  std::vector<EvaluatedFrame> frames;
  for (const slam::FrameRecord& r : system.frames()) {
    if (!r.hasPose() || r.index < 0) continue;
    const auto pose = keyframe_pose.find(r.keyframe);
    if (pose == keyframe_pose.end()) continue;  // its keyframe left the optimised map
    const auto name = static_cast<size_t>(r.index) < result.slam.frame_names.size()
                          ? result.slam.frame_names[static_cast<size_t>(r.index)]
                          : std::string();
    const auto keyframe = keyframe_at_frame.find(r.index);
    frames.push_back({r.index, name, keyframe == keyframe_at_frame.end() ? -1 : keyframe->second,
                      pose->second * Sim3(r.keyframe_from_frame)});
  }
  return frames;
}

std::set<std::string> labelledFrames(const std::vector<EvaluatedFrame>& frames,
                                     const fs::path& labels_dir) {
  std::set<std::string> names;
  for (const EvaluatedFrame& f : frames)
    if (!f.name.empty() && fs::is_regular_file(labelFile(labels_dir, f.name))) names.insert(f.name);
  return names;
}

std::map<std::string, cv::Mat> segmentFrames(const fs::path& input, const Rectifier& rectifier,
                                             semantics::Segmenter& segmenter,
                                             const std::set<std::string>& names) {
  std::map<std::string, cv::Mat> labels;
  const std::unique_ptr<slam::FrameSource> source = slam::openFrameSource(input);
  while (labels.size() < names.size()) {
    const std::optional<slam::InputFrame> frame = source->next();
    if (!frame) break;
    if (!names.count(frame->name)) continue;
    cv::Mat colour, grey;
    rectifier.rectify(frame->image, colour, grey);
    const semantics::Segmentation s = segmenter.segment({colour, frame->index, frame->name});
    labels[frame->name] = semantics::argmaxLabels(s.scores);
  }
  for (const std::string& name : names)
    if (!labels.count(name))
      throw std::runtime_error("evaluation: frame " + name + " is not in " + input.string());
  return labels;
}

MapEvaluation evaluateMap(const std::vector<MappedPoint>& points,
                          const std::vector<EvaluatedFrame>& frames, const Rectifier& rectifier,
                          size_t m, const fs::path& labels_dir,
                          const std::map<std::string, cv::Mat>& single) {
  const PinholeCamera& camera = rectifier.outputCamera();
  eval::ConfusionMatrix single_counts(m), fused(m), crf(m), ceiling(m);
  const std::optional<std::vector<int>> own_truth = ownTruth(points, frames, rectifier, labels_dir);
  MapEvaluation e;
  for (const EvaluatedFrame& f : frames) {
    const fs::path file = labelFile(labels_dir, f.name);
    if (f.name.empty() || !fs::is_regular_file(file)) continue;
    const auto cnn = single.find(f.name);
    if (cnn == single.end())
      throw std::invalid_argument("evaluation: no single-frame prediction for frame " + f.name);
    const cv::Mat& predicted = cnn->second;
    if (predicted.type() != CV_8U || predicted.cols != camera.width ||
        predicted.rows != camera.height)
      throw std::invalid_argument("evaluation: frame " + f.name +
                                  "'s CNN labels are not an 8-bit image of the camera's size");
    const cv::Mat raw = media::readImage(file, cv::IMREAD_UNCHANGED);
    if (raw.type() != CV_8U) throw std::runtime_error(file.string() + ": not an 8-bit label image");
    cv::Mat truth;
    try {
      truth = rectifier.rectifyLabels(raw);
    } catch (const std::exception& error) {
      throw std::runtime_error(file.string() + ": " + error.what());
    }
    const cv::Mat nearest = nearestPoints(points, f, camera);
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u) {
        const int i = nearest.at<int>(v, u);
        if (i < 0) continue;
        const uint8_t t = truth.at<uint8_t>(v, u);
        if (t >= m) continue;  // void
        const MappedPoint& p = points[static_cast<size_t>(i)];
        single_counts.add(t, predicted.at<uint8_t>(v, u));
        fused.add(t, p.label);
        crf.add(t, p.crf_label);
        if (own_truth) {
          const int own = (*own_truth)[static_cast<size_t>(i)];
          ceiling.add(t, own == kNoValue ? static_cast<uint32_t>(m) : static_cast<uint32_t>(own));
        }
        ++e.pixels;
        if (p.dynamic) ++e.dynamic_pixels;
      }
    ++e.frames;
    if (f.keyframe >= 0) ++e.keyframes;
  }
  e.single = eval::computeMetrics(single_counts);
  e.fused = eval::computeMetrics(fused);
  e.crf = eval::computeMetrics(crf);
  if (own_truth) e.ceiling = eval::computeMetrics(ceiling);
  return e;
}

}  // namespace semap::pipeline

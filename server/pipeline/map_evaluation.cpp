#include "pipeline/map_evaluation.h"

#include <map>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace semap::pipeline {

nlohmann::json MapEvaluation::toJson(const ClassSet& classes) const {
  return {{"pixels", pixels},
          {"frames", frames},
          {"single", single.toJson(classes)},
          {"fused", fused.toJson(classes)},
          {"crf", crf.toJson(classes)}};
}

std::string MapEvaluation::table(const ClassSet& classes) const {
  std::string out;
  char line[200];
  std::snprintf(line, sizeof line, "%-14s %10s %10s %10s\n", "class", "single", "fused", "crf");
  out += line;
  for (size_t c = 0; c < classes.size() && c < single.per_class.size(); ++c) {
    if (!single.present[c]) continue;
    std::snprintf(line, sizeof line, "%-14s %9.1f%% %9.1f%% %9.1f%%\n",
                  classes.classes[c].name.c_str(), 100 * single.per_class[c],
                  100 * fused.per_class[c], 100 * crf.per_class[c]);
    out += line;
  }
  auto row = [&](const char* name, double a, double b, double c) {
    std::snprintf(line, sizeof line, "%-14s %9.1f%% %9.1f%% %9.1f%%\n", name, 100 * a, 100 * b,
                  100 * c);
    out += line;
  };
  row("class average", single.class_avg, fused.class_avg, crf.class_avg);
  row("pixel average", single.pixel_avg, fused.pixel_avg, crf.pixel_avg);
  row("mean IoU", single.miou, fused.miou, crf.miou);
  std::snprintf(line, sizeof line, "(%llu map pixels in %d keyframes with ground truth)\n",
                static_cast<unsigned long long>(pixels), frames);
  out += line;
  return out;
}

std::vector<EvaluatedKeyframe> evaluatedKeyframes(const MappingResult& result) {
  std::map<int, Sim3> pose_of;
  for (const auto& [keyframe, pose] : result.slam.system->keyframes())
    pose_of[keyframe->id] = pose.world_from_keyframe;
  std::vector<EvaluatedKeyframe> keyframes;
  for (const KeyframeLabels& k : result.keyframe_labels) {
    const auto pose = pose_of.find(k.keyframe);
    if (pose != pose_of.end()) keyframes.push_back({k.name, pose->second, k.labels});
  }
  return keyframes;
}

MapEvaluation evaluateMap(const std::vector<MappedPoint>& points,
                          const std::vector<EvaluatedKeyframe>& keyframes,
                          const PinholeCamera& camera, size_t m,
                          const std::filesystem::path& labels_dir) {
  eval::ConfusionMatrix single(m), fused(m), crf(m);
  MapEvaluation e;
  for (const EvaluatedKeyframe& k : keyframes) {
    const std::filesystem::path file = labels_dir / (k.name + ".png");
    if (!std::filesystem::is_regular_file(file)) continue;
    if (k.labels.type() != CV_8U || k.labels.cols != camera.width || k.labels.rows != camera.height)
      throw std::invalid_argument("evaluation: keyframe " + k.name +
                                  "'s CNN labels are not an 8-bit image of the camera's size");
    const cv::Mat truth = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
    if (truth.type() != CV_8U || truth.cols != camera.width || truth.rows != camera.height)
      throw std::runtime_error(file.string() + ": not an 8-bit label image of " +
                               std::to_string(camera.width) + "x" + std::to_string(camera.height));
    // The nearest map point per pixel.
    const Sim3 keyframe_from_world = k.world_from_keyframe.inverse();
    cv::Mat depth(camera.height, camera.width, CV_32F, cv::Scalar(0));
    cv::Mat nearest(camera.height, camera.width, CV_32S, cv::Scalar(-1));
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d c = keyframe_from_world * points[i].position.cast<double>();
      if (!(c.z() > 1e-6)) continue;
      const auto u = static_cast<int>(std::floor(camera.fx * c.x() / c.z() + camera.cx + 0.5));
      const auto v = static_cast<int>(std::floor(camera.fy * c.y() / c.z() + camera.cy + 0.5));
      if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
      float& d = depth.at<float>(v, u);
      if (d == 0 || c.z() < d) {
        d = static_cast<float>(c.z());
        nearest.at<int>(v, u) = static_cast<int>(i);
      }
    }
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u) {
        const int i = nearest.at<int>(v, u);
        if (i < 0) continue;
        const uint8_t t = truth.at<uint8_t>(v, u);
        if (t >= m) continue;  // void
        const MappedPoint& p = points[static_cast<size_t>(i)];
        single.add(t, k.labels.at<uint8_t>(v, u));
        fused.add(t, p.label);
        crf.add(t, p.crf_label);
        ++e.pixels;
      }
    ++e.frames;
  }
  e.single = eval::computeMetrics(single);
  e.fused = eval::computeMetrics(fused);
  e.crf = eval::computeMetrics(crf);
  return e;
}

}  // namespace semap::pipeline

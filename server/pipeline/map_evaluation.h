// Semi-dense labelling evaluation, the paper's Table 1 analogue: at every keyframe with a
// ground-truth label image, the map's points are projected into it (z-buffered: the nearest
// point per pixel), and at those pixels the keyframe's own CNN prediction ("single"), the
// fused labels and the fused + CRF labels are compared with the truth.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/transform.h"
#include "eval/label_metrics.h"
#include "pipeline/mapping_session.h"

namespace semap::pipeline {

struct MapEvaluation {
  uint64_t pixels = 0;
  int frames = 0;  // keyframes with ground truth
  eval::LabelMetrics single, fused, crf;

  // {"pixels": N, "frames": F, "single": {...}, "fused": {...}, "crf": {...}}
  nlohmann::json toJson(const ClassSet& classes) const;
  // The three as one table (per-class accuracy, class average, pixel average, mIoU).
  std::string table(const ClassSet& classes) const;
};

// What the evaluation needs of a keyframe: where it was and what its CNN said.
struct EvaluatedKeyframe {
  std::string name;  // the frame's stem: the ground truth is <labels_dir>/<name>.png
  Sim3 world_from_keyframe;
  cv::Mat labels;  // CV_8U, the camera's size
};

// Ground truth: CV_8U class indices (255 void) at the camera's size. Keyframes without a
// label image are skipped.
MapEvaluation evaluateMap(const std::vector<MappedPoint>& points,
                          const std::vector<EvaluatedKeyframe>& keyframes,
                          const PinholeCamera& camera, size_t classes,
                          const std::filesystem::path& labels_dir);

// The keyframes of a session, with their optimised poses.
std::vector<EvaluatedKeyframe> evaluatedKeyframes(const MappingResult& result);

}  // namespace semap::pipeline

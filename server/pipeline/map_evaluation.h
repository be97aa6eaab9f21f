// Semi-dense labelling evaluation, the paper's Table 1 analogue: at every keyframe with a
// ground-truth label image, the map's points are projected into it (z-buffered: the nearest
// point per pixel), and at those pixels the keyframe's own CNN prediction ("single"), the
// fused labels and the fused + CRF labels are compared with the truth.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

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

// Ground truth: <labels_dir>/<frame stem>.png (CV_8U class indices, 255 void) at the
// rectified camera's size. Frames without a label image are skipped.
MapEvaluation evaluateMap(const MappingResult& result, const std::filesystem::path& labels_dir);

}  // namespace semap::pipeline

// Semi-dense labelling evaluation, the paper's Table 1 analogue, on every frame of the input
// that has a ground-truth label image (not only keyframes): the map's points are projected
// into the frame with its optimised pose (z-buffered: the nearest point per pixel), and at
// those pixels the frame's own single-frame CNN prediction ("single"), the map's fused labels
// and its fused + CRF labels are compared with the truth. A dynamic point (mapping_session.h)
// has a position only for the moment its keyframe saw it, so it counts in that frame alone.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/rectifier.h"
#include "core/transform.h"
#include "eval/label_metrics.h"
#include "pipeline/mapping_session.h"

namespace semap::pipeline {

struct MapEvaluation {
  uint64_t pixels = 0;            // map pixels with non-void truth, over all frames
  uint64_t dynamic_pixels = 0;    // of those, pixels of dynamic points
  int frames = 0, keyframes = 0;  // frames with ground truth; of those, keyframes
  eval::LabelMetrics single, fused, crf;

  // {"pixels", "dynamic_pixels", "frames", "keyframes", "single": {...}, "fused": {...},
  //  "crf": {...}}, each layer as eval::LabelMetrics::toJson.
  nlohmann::json toJson(const ClassSet& classes) const;
  // The three side by side: per-class accuracy and IoU, class and pixel average, mean IoU.
  std::string table(const ClassSet& classes) const;
};

// A frame of the mapped input with a pose.
struct EvaluatedFrame {
  int index = -1;     // in the input
  std::string name;   // the input's name for it: the truth is <labels_dir>/<name>.png
  int keyframe = -1;  // the keyframe made from it; -1 for other frames
  Sim3 world_from_camera;
};

// `single` holds the single-frame CNN's labels (CV_8U, rectified size) of every frame to be
// evaluated, by name; ground truth is at the input camera's size and is rectified as the
// frames were. Frames without a label image are skipped; a labelled frame without a single-
// frame prediction is an error (std::invalid_argument).
MapEvaluation evaluateMap(const std::vector<MappedPoint>& points,
                          const std::vector<EvaluatedFrame>& frames, const Rectifier& rectifier,
                          size_t classes, const std::filesystem::path& labels_dir,
                          const std::map<std::string, cv::Mat>& single);

// The frames of a session with a pose, with their optimised poses.
std::vector<EvaluatedFrame> evaluatedFrames(const MappingResult& result);

// The names of `frames` that have a label image in `labels_dir`.
std::set<std::string> labelledFrames(const std::vector<EvaluatedFrame>& frames,
                                     const std::filesystem::path& labels_dir);

// Reads `input` again and runs `segmenter` on each frame named in `names`, rectified as SLAM
// saw it; returns the argmax labels by name. Throws std::runtime_error naming a frame that
// cannot be read or segmented.
std::map<std::string, cv::Mat> segmentFrames(const std::filesystem::path& input,
                                             const Rectifier& rectifier,
                                             semantics::Segmenter& segmenter,
                                             const std::set<std::string>& names);

}  // namespace semap::pipeline

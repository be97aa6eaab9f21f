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
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/rectifier.h"
#include "core/transform.h"
#include "eval/label_metrics.h"
#include "pipeline/mapping_session.h"

namespace semap::pipeline {

// How well the map's dynamic flags find the moving objects, where the input has motion masks
// (a synthetic sequence with traffic: motion/<name>.png, non-zero where something moves).
// A point's truth is the mask of its own keyframe's frame at the pixel it was made from.
struct MotionDetection {
  uint64_t points = 0;   // map points with a mask at their pixel
  uint64_t moving = 0;   // of those, on a moving object
  uint64_t flagged = 0;  // of those, flagged dynamic
  uint64_t correct = 0;  // flagged and moving
  double precision() const { return flagged ? static_cast<double>(correct) / flagged : 1.0; }
  double recall() const { return moving ? static_cast<double>(correct) / moving : 1.0; }
  nlohmann::json toJson() const;
};

struct MapEvaluation {
  uint64_t pixels = 0;            // map pixels with non-void truth, over all frames
  uint64_t dynamic_pixels = 0;    // of those, pixels of dynamic points
  int frames = 0, keyframes = 0;  // frames with ground truth; of those, keyframes
  eval::LabelMetrics single, fused, crf;
  // What the map's geometry allows: each point labelled with the truth at the pixel it was
  // made from in its keyframe (wrong where that is void). The gap between it and the single
  // frame is what no labelling of these points can close: points seen where something else
  // is (a static point through an object the map does not hold, a moving object's points
  // where it has gone). Only when every keyframe with points has a label image.
  std::optional<eval::LabelMetrics> ceiling;
  std::optional<MotionDetection> motion;  // where the truth has motion masks

  // {"pixels", "dynamic_pixels", "frames", "keyframes", "single": {...}, "fused": {...},
  //  "crf": {...}, "ceiling": {...} and "motion": {...} when measured}, each layer as
  //  eval::LabelMetrics::toJson.
  nlohmann::json toJson(const ClassSet& classes) const;
  // The layers side by side: per-class accuracy and IoU, class and pixel average, mean IoU.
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

// Dynamic-point detection against the masks in `motion_dir` (named as the frames, .png, at
// the input camera's size). Throws std::runtime_error when a keyframe has no mask.
MotionDetection evaluateMotion(const std::vector<MappedPoint>& points,
                               const std::vector<EvaluatedFrame>& frames,
                               const Rectifier& rectifier, const std::filesystem::path& motion_dir);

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

// Segmenters turn a keyframe image into per-pixel class probabilities in the map's class set,
// at the image's resolution (docs/architecture.md §5). Implementations: a CNN through OpenCV DNN
// (dnn_segmenter.h), score maps computed elsewhere and stored on disk (precomputed), and the
// simulated CNN for synthetic sequences (simulated). A segmenter is used from one thread at a
// time; SegmentationWorker gives it its own.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "core/class_set.h"
#include "core/score_map.h"

namespace semap::semantics {

struct SegmentRequest {
  cv::Mat image;             // CV_8UC3, OpenCV's BGR order
  int64_t frame_index = -1;  // position in the source
  std::string name;          // the source image's stem ("000042"), for on-disk lookups
};

struct Segmentation {
  ScoreMap scores;          // classes() of the segmenter, image resolution
  double milliseconds = 0;  // time the segmenter spent on it
};

class Segmenter {
 public:
  virtual ~Segmenter() = default;
  // The class set the scores are in.
  virtual const ClassSet& classes() const = 0;
  // Throws std::runtime_error (with the frame's name) when the frame cannot be segmented.
  virtual Segmentation segment(const SegmentRequest& request) = 0;
  // One line for logs and reports: "enet-cityscapes (torch, 480x352, OpenCV CPU)".
  virtual std::string describe() const = 0;
};

// The class index image of `scores` (argmax), CV_8U. A pixel whose scores are flat (within
// one quantisation step: the segmenter had no opinion, e.g. all of ENet's mass on
// "unlabeled") is void (ClassSet::kVoid).
cv::Mat argmaxLabels(const ScoreMap& scores);
// `image` (BGR) blended half and half with the colours of `labels`; void stays as is.
cv::Mat overlay(const cv::Mat& image, const cv::Mat& labels, const ClassSet& classes);

// Score maps from <directory>/<name>.npy, in `classes` (the channel count must match).
std::unique_ptr<Segmenter> makePrecomputedSegmenter(const std::string& directory, ClassSet classes);

}  // namespace semap::semantics

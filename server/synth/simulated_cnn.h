// A simulated CNN for synthetic sequences: class probabilities made from the ground-truth
// labels, wrong in the ways a real network is wrong. Logits are a bonus for the true class,
// plus spatially correlated noise (blurred random fields, so errors come in blobs rather than
// salt and pepper, and differ from frame to frame), plus a confusion bonus towards classes
// that networks mix up (chair/sofa, table/furniture, books/objects, ...). The signal strength
// is calibrated so that single-frame pixel accuracy matches the `accuracy` knob.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/class_set.h"
#include "core/score_map.h"

namespace semap::synth {

struct SimulatedCnnOptions {
  double accuracy = 0.70;      // target single-frame pixel accuracy (the paper's is 68.5 %)
  double blob_size_px = 12.0;  // std. dev. of the noise's blur at 640 px width, scaled with width
  double confusion = 0.8;      // extra logit towards a confusable class (noise std. dev. = 1)
  uint32_t seed = 1;

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("accuracy", self.accuracy);
    visit("blob_size_px", self.blob_size_px);
    visit("confusion", self.confusion);
    visit("seed", self.seed);
  }
  void validate() const;
};

class SimulatedCnn {
 public:
  // `calibration_labels`: a few ground-truth label images of the sequence (CV_8U), used to
  // find the signal strength that gives `accuracy`. Throws if they are empty or all void.
  SimulatedCnn(const ClassSet& classes, SimulatedCnnOptions options,
               const std::vector<cv::Mat>& calibration_labels);

  // Scores for frame `frame_index` with ground truth `labels`; void pixels get uniform scores.
  // Deterministic in (options.seed, frame_index).
  ScoreMap predict(const cv::Mat& labels, int frame_index) const;

  double signalStrength() const { return signal_; }
  // The confusion partners of each class (indices), from the class names.
  const std::vector<std::vector<int>>& confusablePairs() const { return confusable_; }

 private:
  // Argmax accuracy on `labels` with their noise fields at signal strength `signal`.
  double accuracyAt(const std::vector<cv::Mat>& labels,
                    const std::vector<std::vector<cv::Mat>>& noise_per_frame, double signal) const;
  std::vector<cv::Mat> noiseFields(int width, int height, int frame_index) const;

  ClassSet classes_;
  SimulatedCnnOptions options_;
  std::vector<std::vector<int>> confusable_;
  double signal_ = 2.0;
};

// Pixel accuracy of `scores`' argmax against `labels`, void pixels ignored.
double pixelAccuracy(const ScoreMap& scores, const cv::Mat& labels, const ClassSet& classes);

}  // namespace semap::synth

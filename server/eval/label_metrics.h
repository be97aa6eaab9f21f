// Labelling metrics as in the paper's Table 1: per-class accuracy (recall), class average,
// pixel average; plus per-class IoU, mean IoU and the confusion matrix. Void ground truth
// (any label >= the number of classes) is ignored; a prediction outside the class set
// counts as wrong. Averages run over the classes present in the ground truth.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/class_set.h"

namespace semap::eval {

class ConfusionMatrix {
 public:
  explicit ConfusionMatrix(size_t classes)
      : classes_(classes), counts_(classes * (classes + 1), 0) {}

  // Counts one pixel (or point). Ignored when `truth` is void.
  void add(uint32_t truth, uint32_t predicted, uint64_t weight = 1);
  // Counts every pixel of two label images of the same size (CV_8U).
  void addImages(const cv::Mat& truth, const cv::Mat& predicted);
  void merge(const ConfusionMatrix& other);

  size_t classes() const { return classes_; }
  // Pixels of true class `truth` predicted as `predicted`; predicted == classes() counts
  // predictions outside the set.
  uint64_t count(size_t truth, size_t predicted) const {
    return counts_[truth * (classes_ + 1) + predicted];
  }
  uint64_t total() const;
  uint64_t truthCount(size_t c) const;      // row sum
  uint64_t predictedCount(size_t c) const;  // column sum

  // {"rows": "truth", "columns": "predicted", "classes": [names..., "outside"],
  //  "counts": [[...], ...]}: one row per true class, the last column counts predictions
  // outside the class set.
  nlohmann::json toJson(const ClassSet& classes) const;

 private:
  size_t classes_;
  std::vector<uint64_t> counts_;  // classes x (classes + 1)
};

struct LabelMetrics {
  uint64_t pixels = 0;                // non-void pixels counted
  double pixel_avg = 0;               // fraction correct over all pixels
  double class_avg = 0;               // mean per-class accuracy over present classes
  double miou = 0;                    // mean IoU over present classes
  std::vector<double> per_class;      // accuracy per class; NaN where absent
  std::vector<double> per_class_iou;  // IoU per class; NaN where absent
  std::vector<bool> present;

  // {"pixels", "pixel_avg", "class_avg", "miou", "per_class": {name: acc|null}, "per_class_iou":
  // ...}
  nlohmann::json toJson(const ClassSet& classes) const;
};

LabelMetrics computeMetrics(const ConfusionMatrix& confusion);

// A readable table: one row per class (accuracy, IoU, pixels), then the averages.
std::string formatMetricsTable(const LabelMetrics& metrics, const ClassSet& classes);

}  // namespace semap::eval

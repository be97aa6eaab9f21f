#include "eval/label_metrics.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace semap::eval {

void ConfusionMatrix::add(uint32_t truth, uint32_t predicted, uint64_t weight) {
  if (truth >= classes_) return;
  counts_[truth * (classes_ + 1) + std::min<size_t>(predicted, classes_)] += weight;
}

void ConfusionMatrix::addImages(const cv::Mat& truth, const cv::Mat& predicted) {
  if (truth.type() != CV_8U || predicted.type() != CV_8U)
    throw std::invalid_argument("labels must be 8-bit single-channel images");
  if (truth.size() != predicted.size())
    throw std::invalid_argument("label images differ in size: " + std::to_string(truth.cols) + "x" +
                                std::to_string(truth.rows) + " vs " +
                                std::to_string(predicted.cols) + "x" +
                                std::to_string(predicted.rows));
  for (int y = 0; y < truth.rows; ++y) {
    const uint8_t* t = truth.ptr<uint8_t>(y);
    const uint8_t* p = predicted.ptr<uint8_t>(y);
    for (int x = 0; x < truth.cols; ++x) add(t[x], p[x]);
  }
}

void ConfusionMatrix::merge(const ConfusionMatrix& other) {
  if (other.classes_ != classes_) throw std::invalid_argument("confusion matrices differ in size");
  for (size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
}

uint64_t ConfusionMatrix::total() const {
  uint64_t sum = 0;
  for (uint64_t c : counts_) sum += c;
  return sum;
}

uint64_t ConfusionMatrix::truthCount(size_t c) const {
  uint64_t sum = 0;
  for (size_t p = 0; p <= classes_; ++p) sum += count(c, p);
  return sum;
}

uint64_t ConfusionMatrix::predictedCount(size_t c) const {
  uint64_t sum = 0;
  for (size_t t = 0; t < classes_; ++t) sum += count(t, c);
  return sum;
}

nlohmann::json ConfusionMatrix::toJson(const ClassSet& classes) const {
  nlohmann::json names = nlohmann::json::array(), rows = nlohmann::json::array();
  for (size_t c = 0; c < classes_; ++c)
    names.push_back(c < classes.size() ? classes.classes[c].name : std::to_string(c));
  names.push_back("outside");
  for (size_t t = 0; t < classes_; ++t) {
    nlohmann::json row = nlohmann::json::array();
    for (size_t p = 0; p <= classes_; ++p) row.push_back(count(t, p));
    rows.push_back(row);
  }
  return {{"rows", "truth"}, {"columns", "predicted"}, {"classes", names}, {"counts", rows}};
}

LabelMetrics computeMetrics(const ConfusionMatrix& confusion) {
  const size_t m = confusion.classes();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  LabelMetrics out;
  out.per_class.assign(m, nan);
  out.per_class_iou.assign(m, nan);
  out.present.assign(m, false);
  out.pixels = confusion.total();
  uint64_t correct = 0;
  size_t present = 0;
  double accuracy_sum = 0, iou_sum = 0;
  for (size_t c = 0; c < m; ++c) {
    const uint64_t truth = confusion.truthCount(c);
    const uint64_t hits = confusion.count(c, c);
    correct += hits;
    if (truth == 0) continue;
    out.present[c] = true;
    ++present;
    out.per_class[c] = static_cast<double>(hits) / static_cast<double>(truth);
    const uint64_t union_count = truth + confusion.predictedCount(c) - hits;
    out.per_class_iou[c] = static_cast<double>(hits) / static_cast<double>(union_count);
    accuracy_sum += out.per_class[c];
    iou_sum += out.per_class_iou[c];
  }
  if (out.pixels > 0)
    out.pixel_avg = static_cast<double>(correct) / static_cast<double>(out.pixels);
  if (present > 0) {
    out.class_avg = accuracy_sum / present;
    out.miou = iou_sum / present;
  }
  return out;
}

nlohmann::json LabelMetrics::toJson(const ClassSet& classes) const {
  nlohmann::json accuracy = nlohmann::json::object(), iou = nlohmann::json::object();
  for (size_t c = 0; c < per_class.size(); ++c) {
    const std::string& name = c < classes.size() ? classes.classes[c].name : std::to_string(c);
    accuracy[name] = present[c] ? nlohmann::json(per_class[c]) : nlohmann::json(nullptr);
    iou[name] = present[c] ? nlohmann::json(per_class_iou[c]) : nlohmann::json(nullptr);
  }
  return {{"pixels", pixels}, {"pixel_avg", pixel_avg}, {"class_avg", class_avg},
          {"miou", miou},     {"per_class", accuracy},  {"per_class_iou", iou}};
}

std::string formatMetricsTable(const LabelMetrics& metrics, const ClassSet& classes) {
  std::string out;
  char line[160];
  std::snprintf(line, sizeof line, "%-14s %9s %9s\n", "class", "accuracy", "IoU");
  out += line;
  for (size_t c = 0; c < metrics.per_class.size(); ++c) {
    const std::string name = c < classes.size() ? classes.classes[c].name : std::to_string(c);
    if (metrics.present[c])
      std::snprintf(line, sizeof line, "%-14s %8.1f%% %8.1f%%\n", name.c_str(),
                    100 * metrics.per_class[c], 100 * metrics.per_class_iou[c]);
    else
      std::snprintf(line, sizeof line, "%-14s %9s %9s\n", name.c_str(), "-", "-");
    out += line;
  }
  std::snprintf(
      line, sizeof line,
      "pixel average %6.1f%%   class average %6.1f%%   mean IoU %6.1f%%   (%llu pixels)\n",
      100 * metrics.pixel_avg, 100 * metrics.class_avg, 100 * metrics.miou,
      static_cast<unsigned long long>(metrics.pixels));
  out += line;
  return out;
}

}  // namespace semap::eval

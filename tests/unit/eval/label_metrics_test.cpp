// Labelling metrics against a confusion matrix computed by hand.
#include "eval/label_metrics.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace semap::eval {
namespace {

TEST(LabelMetrics, MatchHandComputedValues) {
  // Three classes. Truth 0: 8 right, 2 as class 1. Truth 1: 3 right, 1 as 0, 1 as 2.
  // Truth 2: absent from the ground truth, but predicted once (from truth 1).
  // Void truth (7) is ignored, a prediction outside the set (9) counts as wrong.
  ConfusionMatrix m(3);
  m.add(0, 0, 8);
  m.add(0, 1, 2);
  m.add(1, 1, 3);
  m.add(1, 0, 1);
  m.add(1, 2, 1);
  m.add(1, 9, 1);
  m.add(7, 0, 100);
  const LabelMetrics r = computeMetrics(m);
  EXPECT_EQ(r.pixels, 16u);
  EXPECT_DOUBLE_EQ(r.pixel_avg, 11.0 / 16.0);
  EXPECT_DOUBLE_EQ(r.per_class[0], 0.8);
  EXPECT_DOUBLE_EQ(r.per_class[1], 0.5);
  EXPECT_FALSE(r.present[2]);
  EXPECT_TRUE(std::isnan(r.per_class[2]));
  EXPECT_DOUBLE_EQ(r.class_avg, (0.8 + 0.5) / 2);
  // IoU 0: 8 / (10 + 9 - 8); IoU 1: 3 / (6 + 5 - 3).
  EXPECT_DOUBLE_EQ(r.per_class_iou[0], 8.0 / 11.0);
  EXPECT_DOUBLE_EQ(r.per_class_iou[1], 3.0 / 8.0);
  EXPECT_DOUBLE_EQ(r.miou, (8.0 / 11.0 + 3.0 / 8.0) / 2);

  ClassSet set{"abc", {{"a", {}}, {"b", {}}, {"c", {}}}};
  const nlohmann::json j = r.toJson(set);
  EXPECT_TRUE(j["per_class"]["c"].is_null());
  EXPECT_DOUBLE_EQ(j["per_class"]["a"].get<double>(), 0.8);
  const nlohmann::json c = m.toJson(set);
  EXPECT_EQ(c["counts"][1], (nlohmann::json{1, 3, 1, 1}));  // truth 1: as 0, 1, 2, outside
  EXPECT_EQ(c["classes"].back(), "outside");
  const std::string table = formatMetricsTable(r, set);
  EXPECT_NE(table.find("class average   65.0%"), std::string::npos) << table;
}

TEST(LabelMetrics, ImagesAreCountedPixelByPixel) {
  cv::Mat truth = (cv::Mat_<uint8_t>(2, 3) << 0, 1, 255, 1, 1, 0);
  cv::Mat pred = (cv::Mat_<uint8_t>(2, 3) << 0, 0, 1, 1, 1, 1);
  ConfusionMatrix m(2);
  m.addImages(truth, pred);
  EXPECT_EQ(m.total(), 5u);
  EXPECT_EQ(m.count(1, 1), 2u);
  EXPECT_EQ(m.count(1, 0), 1u);
  EXPECT_EQ(m.count(0, 1), 1u);
  EXPECT_THROW(m.addImages(truth, cv::Mat(3, 3, CV_8U)), std::invalid_argument);
  ConfusionMatrix other(2);
  other.merge(m);
  EXPECT_EQ(other.total(), 5u);
  EXPECT_THROW(ConfusionMatrix(3).merge(m), std::invalid_argument);
}

}  // namespace
}  // namespace semap::eval

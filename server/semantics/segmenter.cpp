#include "semantics/segmenter.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>

namespace semap::semantics {
namespace {

class PrecomputedSegmenter final : public Segmenter {
 public:
  PrecomputedSegmenter(std::string directory, ClassSet classes)
      : directory_(std::move(directory)), classes_(std::move(classes)) {
    if (!std::filesystem::is_directory(directory_))
      throw std::runtime_error("precomputed scores: not a directory: " + directory_);
  }

  const ClassSet& classes() const override { return classes_; }

  Segmentation segment(const SegmentRequest& request) override {
    const auto start = std::chrono::steady_clock::now();
    const std::filesystem::path file = std::filesystem::path(directory_) / (request.name + ".npy");
    Segmentation out;
    out.scores = loadNpy(file);
    if (out.scores.classes != static_cast<int>(classes_.size()))
      throw std::runtime_error(file.string() + ": " + std::to_string(out.scores.classes) +
                               " classes, the class set " + classes_.name + " has " +
                               std::to_string(classes_.size()));
    if (!request.image.empty() &&
        (out.scores.width != request.image.cols || out.scores.height != request.image.rows))
      throw std::runtime_error(file.string() + ": scores are " + std::to_string(out.scores.width) +
                               "x" + std::to_string(out.scores.height) + ", the image " +
                               std::to_string(request.image.cols) + "x" +
                               std::to_string(request.image.rows));
    out.milliseconds =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return out;
  }

  std::string describe() const override { return "precomputed scores in " + directory_; }

 private:
  std::string directory_;
  ClassSet classes_;
};

}  // namespace

cv::Mat argmaxLabels(const ScoreMap& scores) {
  cv::Mat labels(scores.height, scores.width, CV_8U);
  for (int y = 0; y < scores.height; ++y)
    for (int x = 0; x < scores.width; ++x) {
      const uint8_t* p = scores.pixel(x, y);
      const uint8_t* high = std::max_element(p, p + scores.classes);  // first maximum
      const uint8_t low = *std::min_element(p, p + scores.classes);
      labels.at<uint8_t>(y, x) =
          *high - low <= 1 ? ClassSet::kVoid : static_cast<uint8_t>(high - p);
    }
  return labels;
}

cv::Mat overlay(const cv::Mat& image, const cv::Mat& labels, const ClassSet& classes) {
  cv::Mat out = image.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const uint8_t l = labels.at<uint8_t>(y, x);
      if (classes.isVoid(l)) continue;
      const auto& rgb = classes.classes[l].rgb;
      cv::Vec3b& p = out.at<cv::Vec3b>(y, x);
      p = cv::Vec3b(static_cast<uint8_t>((p[0] + rgb[2]) / 2),
                    static_cast<uint8_t>((p[1] + rgb[1]) / 2),
                    static_cast<uint8_t>((p[2] + rgb[0]) / 2));
    }
  return out;
}

std::unique_ptr<Segmenter> makePrecomputedSegmenter(const std::string& directory,
                                                    ClassSet classes) {
  return std::make_unique<PrecomputedSegmenter>(directory, std::move(classes));
}

}  // namespace semap::semantics

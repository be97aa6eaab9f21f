#include "synth/simulated_cnn.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string_view>

namespace semap::synth {
namespace {

// Pairs of class names that segmentation networks confuse (indoor and street scenes).
constexpr std::pair<std::string_view, std::string_view> kConfusions[] = {
    {"chair", "sofa"},   {"table", "furniture"}, {"books", "objects"},
    {"painting", "tv"},  {"wall", "ceiling"},    {"window", "wall"},
    {"bed", "sofa"},     {"road", "pavement"},   {"building", "fence"},
    {"pole", "sign"},    {"tree", "building"},   {"pedestrian", "bicyclist"},
    {"car", "building"}, {"sky", "building"},
};

// Noise fields are drawn at a quarter of the image size and blurred there: cheap, and the
// blur hides the upsampling.
constexpr int kNoiseDownsample = 4;

}  // namespace

void SimulatedCnnOptions::validate() const {
  if (!(accuracy > 0.05 && accuracy < 0.999))
    throw std::invalid_argument("simulated CNN: accuracy must be in (0.05, 0.999)");
  if (!(blob_size_px > 0)) throw std::invalid_argument("simulated CNN: blob_size_px must be > 0");
  if (!(confusion >= 0)) throw std::invalid_argument("simulated CNN: confusion must be >= 0");
}

SimulatedCnn::SimulatedCnn(const ClassSet& classes, SimulatedCnnOptions options,
                           const std::vector<cv::Mat>& calibration_labels)
    : classes_(classes), options_(options), confusable_(classes.size()) {
  options_.validate();
  for (const auto& [a, b] : kConfusions) {
    const auto ia = classes_.find(a), ib = classes_.find(b);
    if (!ia || !ib) continue;
    confusable_[*ia].push_back(*ib);
    confusable_[*ib].push_back(*ia);
  }
  if (calibration_labels.empty())
    throw std::invalid_argument("simulated CNN: no label images to calibrate on");
  // Calibration frames get their own noise (frame indices no real frame uses).
  std::vector<std::vector<cv::Mat>> noise;
  for (size_t f = 0; f < calibration_labels.size(); ++f)
    noise.push_back(noiseFields(calibration_labels[f].cols, calibration_labels[f].rows,
                                -1 - static_cast<int>(f)));
  // Accuracy grows monotonically with the signal strength: bisect.
  double low = 0.0, high = 12.0;
  if (accuracyAt(calibration_labels, noise, high) < options_.accuracy)
    throw std::invalid_argument("simulated CNN: cannot reach the requested accuracy");
  for (int step = 0; step < 18; ++step) {
    const double mid = 0.5 * (low + high);
    (accuracyAt(calibration_labels, noise, mid) < options_.accuracy ? low : high) = mid;
  }
  signal_ = 0.5 * (low + high);
}

std::vector<cv::Mat> SimulatedCnn::noiseFields(int width, int height, int frame_index) const {
  const int w = std::max(1, width / kNoiseDownsample), h = std::max(1, height / kNoiseDownsample);
  const double sigma = options_.blob_size_px * (width / 640.0) / kNoiseDownsample;
  std::mt19937_64 rng(options_.seed * 0x9e3779b97f4a7c15ull + static_cast<uint64_t>(frame_index));
  std::normal_distribution<float> normal(0.f, 1.f);
  std::vector<cv::Mat> fields;
  for (size_t c = 0; c < classes_.size(); ++c) {
    cv::Mat small(h, w, CV_32F);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) small.at<float>(y, x) = normal(rng);
    cv::GaussianBlur(small, small, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
    cv::Scalar mean, stddev;
    cv::meanStdDev(small, mean, stddev);
    small = (small - mean[0]) / std::max(stddev[0], 1e-6);  // unit variance whatever the blur
    cv::Mat full;
    cv::resize(small, full, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
    fields.push_back(full);
  }
  return fields;
}

double SimulatedCnn::accuracyAt(const std::vector<cv::Mat>& labels,
                                const std::vector<std::vector<cv::Mat>>& noise_per_frame,
                                double signal) const {
  size_t correct = 0, total = 0;
  for (size_t f = 0; f < labels.size(); ++f) {
    const cv::Mat& l = labels[f];
    const std::vector<cv::Mat>& noise = noise_per_frame[f];
    for (int y = 0; y < l.rows; ++y)
      for (int x = 0; x < l.cols; ++x) {
        const int truth = l.at<uint8_t>(y, x);
        if (classes_.isVoid(truth)) continue;
        int best = 0;
        float best_logit = -1e30f;
        for (int c = 0; c < static_cast<int>(classes_.size()); ++c) {
          float logit = noise[c].at<float>(y, x);
          if (c == truth) logit += static_cast<float>(signal);
          for (int partner : confusable_[truth])
            if (partner == c) logit += static_cast<float>(options_.confusion);
          if (logit > best_logit) best_logit = logit, best = c;
        }
        correct += best == truth;
        ++total;
      }
  }
  if (total == 0) throw std::invalid_argument("simulated CNN: calibration labels are all void");
  return static_cast<double>(correct) / static_cast<double>(total);
}

ScoreMap SimulatedCnn::predict(const cv::Mat& labels, int frame_index) const {
  if (labels.type() != CV_8U) throw std::invalid_argument("simulated CNN: labels must be CV_8U");
  const int m = static_cast<int>(classes_.size());
  ScoreMap scores(labels.cols, labels.rows, m);
  const std::vector<cv::Mat> noise = noiseFields(labels.cols, labels.rows, frame_index);
  std::vector<float> logits(m);
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x) {
      const int truth = labels.at<uint8_t>(y, x);
      uint8_t* out = scores.pixel(x, y);
      if (classes_.isVoid(truth)) {
        std::fill(out, out + m, static_cast<uint8_t>(std::lround(255.0 / m)));
        continue;
      }
      float max_logit = -1e30f;
      for (int c = 0; c < m; ++c) {
        logits[c] = noise[c].at<float>(y, x) + (c == truth ? static_cast<float>(signal_) : 0.f);
        max_logit = std::max(max_logit, logits[c]);
      }
      for (int partner : confusable_[truth]) {
        logits[partner] += static_cast<float>(options_.confusion);
        max_logit = std::max(max_logit, logits[partner]);
      }
      float sum = 0;
      for (float& l : logits) sum += (l = std::exp(l - max_logit));
      for (int c = 0; c < m; ++c)
        out[c] = static_cast<uint8_t>(std::lround(255.f * logits[c] / sum));
    }
  return scores;
}

double pixelAccuracy(const ScoreMap& scores, const cv::Mat& labels, const ClassSet& classes) {
  size_t correct = 0, total = 0;
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x) {
      const int truth = labels.at<uint8_t>(y, x);
      if (classes.isVoid(truth)) continue;
      correct += scores.argmax(x, y) == truth;
      ++total;
    }
  return total == 0 ? 0.0 : static_cast<double>(correct) / static_cast<double>(total);
}

}  // namespace semap::synth

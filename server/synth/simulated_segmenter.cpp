#include "synth/simulated_segmenter.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>

#include "core/media.h"

namespace semap::synth {

using semantics::Segmentation;
using semantics::Segmenter;
using semantics::SegmentRequest;
namespace fs = std::filesystem;
namespace {

cv::Mat readLabels(const fs::path& file) {
  cv::Mat labels = media::readImage(file, cv::IMREAD_UNCHANGED);
  if (labels.empty() || labels.type() != CV_8U)
    throw std::runtime_error("cannot read label image " + file.string());
  return labels;
}

class SimulatedSegmenter final : public Segmenter {
 public:
  SimulatedSegmenter(std::string labels_dir, const ClassSet& classes,
                     const SimulatedCnnOptions& options, const std::vector<cv::Mat>& calibration)
      : labels_dir_(std::move(labels_dir)),
        classes_(classes),
        cnn_(classes, options, calibration) {}

  const ClassSet& classes() const override { return classes_; }

  Segmentation segment(const SegmentRequest& request) override {
    const auto start = std::chrono::steady_clock::now();
    const cv::Mat labels = readLabels(fs::path(labels_dir_) / (request.name + ".png"));
    if (!request.image.empty() && labels.size() != request.image.size())
      throw std::runtime_error("frame " + request.name + ": labels and image differ in size");
    Segmentation out;
    out.scores = cnn_.predict(labels, static_cast<int>(request.frame_index));
    out.milliseconds =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return out;
  }

  std::string describe() const override {
    return "simulated CNN (signal " + std::to_string(cnn_.signalStrength()) + ") on " + labels_dir_;
  }

 private:
  std::string labels_dir_;
  ClassSet classes_;
  SimulatedCnn cnn_;
};

}  // namespace

std::unique_ptr<Segmenter> makeSimulatedSegmenter(const std::string& labels_dir,
                                                  const ClassSet& classes,
                                                  const SimulatedCnnOptions& options) {
  std::vector<fs::path> files;
  if (fs::is_directory(labels_dir))
    for (const auto& entry : fs::directory_iterator(labels_dir))
      if (entry.path().extension() == ".png") files.push_back(entry.path());
  if (files.empty()) throw std::runtime_error("simulated CNN: no label images in " + labels_dir);
  std::sort(files.begin(), files.end());
  std::vector<cv::Mat> calibration;
  const size_t samples = std::min<size_t>(5, files.size());
  for (size_t k = 0; k < samples; ++k)
    calibration.push_back(
        readLabels(files[k * (files.size() - 1) / std::max<size_t>(1, samples - 1)]));
  return std::make_unique<SimulatedSegmenter>(labels_dir, classes, options, calibration);
}

}  // namespace semap::synth

#include "semantics/dnn_segmenter.h"

#include <chrono>
#include <cmath>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "core/log.h"

namespace semap::semantics {
namespace {

cv::dnn::Net readNetwork(const ModelManifest& m) {
  const std::string model = m.model_file.string(), config = m.config_file.string();
  try {
    cv::dnn::Net net;
    if (m.format == "onnx")
      net = cv::dnn::readNetFromONNX(model);
    else if (m.format == "torch")
      net = cv::dnn::readNetFromTorch(model);
    else if (m.format == "caffe")
      net = cv::dnn::readNetFromCaffe(config, model);
    else
      net = cv::dnn::readNetFromTensorflow(model, config);
    if (net.empty()) throw std::runtime_error("OpenCV returned an empty network");
    return net;
  } catch (const cv::Exception& e) {
    throw std::runtime_error("model '" + m.name + "': OpenCV cannot read " + model + " as " +
                             m.format + ": " + e.what());
  }
}

class DnnSegmenter final : public Segmenter {
 public:
  DnnSegmenter(const ModelManifest& manifest, const ClassSet& target, const DnnOptions& options)
      : manifest_(manifest), remap_(manifest.remapTo(target)), net_(readNetwork(manifest)) {
    if (options.input_width > 0) manifest_.input_width = options.input_width;
    if (options.input_height > 0) manifest_.input_height = options.input_height;
    if (options.threads > 0) cv::setNumThreads(options.threads);
    backend_ = "OpenCV CPU";
    if (options.backend == "vulkan") {
      bool available = false;
      for (const auto& [backend, device] : cv::dnn::getAvailableBackends())
        available |= backend == cv::dnn::DNN_BACKEND_VKCOM;
      if (available) {
        net_.setPreferableBackend(cv::dnn::DNN_BACKEND_VKCOM);
        net_.setPreferableTarget(cv::dnn::DNN_TARGET_VULKAN);
        backend_ = "OpenCV Vulkan";
      } else {
        log::warn("segment", "this OpenCV build has no Vulkan DNN backend; using the CPU");
      }
    } else if (options.backend != "cpu") {
      throw std::invalid_argument("unknown DNN backend '" + options.backend + "' (cpu, vulkan)");
    }
    // One forward pass on a blank image proves the network runs and has the channels the
    // manifest promises, before any real frame depends on it.
    const cv::Mat probe(manifest_.keep_aspect ? manifest_.input_width : manifest_.input_height,
                        manifest_.input_width, CV_8UC3, cv::Scalar(128, 128, 128));
    const cv::Mat logits = forward(probe);
    if (logits.dims != 4 || logits.size[1] != static_cast<int>(manifest_.output_channels.size()))
      throw std::runtime_error(
          "model '" + manifest_.name + "': the network outputs " +
          (logits.dims == 4 ? std::to_string(logits.size[1]) : std::string("non-4-D")) +
          " channels, the manifest " + manifest_.manifest_file.string() + " lists " +
          std::to_string(manifest_.output_channels.size()));
  }

  const ClassSet& classes() const override { return remap_.target(); }

  Segmentation segment(const SegmentRequest& request) override {
    if (request.image.empty() || request.image.type() != CV_8UC3)
      throw std::runtime_error("frame " + request.name + ": expected a BGR 8-bit image");
    const auto start = std::chrono::steady_clock::now();
    const cv::Mat logits = forward(request.image);
    Segmentation out;
    out.scores = scoresFromLogits(logits, remap_, request.image.cols, request.image.rows);
    out.milliseconds =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return out;
  }

  std::string describe() const override {
    return manifest_.name + " (" + manifest_.format + ", " + std::to_string(manifest_.input_width) +
           "x" +
           (manifest_.keep_aspect ? std::string("auto") : std::to_string(manifest_.input_height)) +
           ", " + backend_ + ")";
  }

 private:
  cv::Size inputSize(const cv::Mat& image) const {
    if (!manifest_.keep_aspect) return {manifest_.input_width, manifest_.input_height};
    const int k = manifest_.size_multiple;
    const double h = static_cast<double>(manifest_.input_width) * image.rows / image.cols;
    return {manifest_.input_width, std::max(k, static_cast<int>(std::lround(h / k)) * k)};
  }

  cv::Mat forward(const cv::Mat& image) {
    const cv::Size size = inputSize(image);
    // blobFromImage subtracts the mean (in the image's channel order after the swap) and then
    // scales; the per-channel std is applied to the blob afterwards.
    const cv::Scalar mean(manifest_.mean[0] / manifest_.scale, manifest_.mean[1] / manifest_.scale,
                          manifest_.mean[2] / manifest_.scale);
    cv::Mat blob = cv::dnn::blobFromImage(image, manifest_.scale, size, mean, manifest_.rgb, false);
    for (int c = 0; c < 3; ++c)
      if (manifest_.stddev[c] != 1.0) {
        cv::Mat plane(size.height, size.width, CV_32F, blob.ptr<float>(0, c));
        plane /= manifest_.stddev[c];
      }
    net_.setInput(blob);
    try {
      return net_.forward().clone();
    } catch (const cv::Exception& e) {
      throw std::runtime_error("model '" + manifest_.name + "' failed: " + e.what());
    }
  }

  ModelManifest manifest_;
  ClassRemap remap_;
  cv::dnn::Net net_;
  std::string backend_;
};

}  // namespace

ScoreMap scoresFromLogits(const cv::Mat& logits, const ClassRemap& remap, int width, int height) {
  const std::vector<int>& mapping = remap.mapping();
  const int channels = static_cast<int>(mapping.size());
  if (logits.dims != 4 || logits.size[0] != 1 || logits.size[1] != channels ||
      logits.type() != CV_32F)
    throw std::invalid_argument("scoresFromLogits: expected 1 x " + std::to_string(channels) +
                                " x h x w float logits");
  const int h = logits.size[2], w = logits.size[3];
  const int m = static_cast<int>(remap.target().size());
  // Softmax over all channels at the network's resolution, summed into target classes.
  std::vector<cv::Mat> target(m);
  for (cv::Mat& t : target) t = cv::Mat::zeros(h, w, CV_32F);
  std::vector<const float*> planes(channels);
  for (int c = 0; c < channels; ++c) planes[c] = logits.ptr<float>(0, c);
  std::vector<float> e(channels);
  for (int i = 0; i < h * w; ++i) {
    float max_logit = planes[0][i];
    for (int c = 1; c < channels; ++c) max_logit = std::max(max_logit, planes[c][i]);
    float sum = 0;
    for (int c = 0; c < channels; ++c) sum += (e[c] = std::exp(planes[c][i] - max_logit));
    for (int c = 0; c < channels; ++c)
      if (mapping[c] >= 0) target[mapping[c]].ptr<float>()[i] += e[c] / sum;
  }
  ScoreMap scores(width, height, m);
  std::vector<cv::Mat> resized(m);
  for (int t = 0; t < m; ++t)
    cv::resize(target[t], resized[t], cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      float mass = 0;
      for (int t = 0; t < m; ++t) mass += resized[t].at<float>(y, x);
      uint8_t* out = scores.pixel(x, y);
      // Renormalise over the classes kept; all mass dropped (e.g. "unlabeled") = no opinion.
      for (int t = 0; t < m; ++t)
        out[t] = static_cast<uint8_t>(std::lround(mass > 1e-6f
                                                      ? 255.f * resized[t].at<float>(y, x) / mass
                                                      : 255.f / static_cast<float>(m)));
    }
  return scores;
}

std::unique_ptr<Segmenter> makeDnnSegmenter(const ModelManifest& manifest, const ClassSet& target,
                                            const DnnOptions& options) {
  return std::make_unique<DnnSegmenter>(manifest, target, options);
}

}  // namespace semap::semantics

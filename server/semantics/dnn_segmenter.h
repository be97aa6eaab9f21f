// A CNN described by a ModelManifest, run through OpenCV's DNN module: resize to the
// network's input, normalise, forward, softmax over the output channels, remap into the
// target class set, resize the probabilities back to the image.
#pragma once

#include <memory>
#include <opencv2/core.hpp>

#include "semantics/model_manifest.h"
#include "semantics/segmenter.h"

namespace semap::semantics {

struct DnnOptions {  // not JSON: `semap segment`'s flags
  // "cpu", or "vulkan" for OpenCV's Vulkan backend; a backend the OpenCV build lacks falls
  // back to the CPU with a warning.
  std::string backend = "cpu";
  int threads = 0;  // OpenCV threads for the forward pass; 0 = OpenCV's default
  // Override the manifest's input size (0 = keep): for finding the best size.
  int input_width = 0;
  int input_height = 0;
};

// Loads the network; throws std::runtime_error naming the manifest for a file OpenCV cannot
// read, or a network whose output channel count differs from the manifest's.
std::unique_ptr<Segmenter> makeDnnSegmenter(const ModelManifest& manifest, const ClassSet& target,
                                            const DnnOptions& options = {});

// The post-processing step alone (testable without a network): `logits` is 1 x C x h x w
// (CV_32F), C = remap.mapping().size(). Returns probabilities in the remap's target set at
// width x height (bilinear). Pixels whose mass all went to dropped channels get uniform
// scores.
ScoreMap scoresFromLogits(const cv::Mat& logits, const ClassRemap& remap, int width, int height);

}  // namespace semap::semantics

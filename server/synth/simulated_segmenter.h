// The simulated CNN (synth/simulated_cnn.h) behind the segmenter interface, for synthetic
// sequences: it reads the ground-truth labels of the frame (<labels_dir>/<name>.png) and
// corrupts them. It lives here, not in semantics: segmentation knows nothing of synthetic data.
#pragma once

#include <memory>
#include <string>

#include "semantics/segmenter.h"
#include "synth/simulated_cnn.h"

namespace semap::synth {

// Calibrates on up to five label images spread over `labels_dir`. Throws if the directory
// has no label images.
std::unique_ptr<semantics::Segmenter> makeSimulatedSegmenter(
    const std::string& labels_dir, const ClassSet& classes,
    const SimulatedCnnOptions& options = {});

}  // namespace semap::synth

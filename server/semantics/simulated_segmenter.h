// The simulated CNN (synth/simulated_cnn.h) as a Segmenter, for synthetic sequences: it reads
// the ground-truth labels of the frame (<labels_dir>/<name>.png) and corrupts them.
#pragma once

#include <memory>
#include <string>

#include "semantics/segmenter.h"
#include "synth/simulated_cnn.h"

namespace semap::semantics {

// Calibrates on up to five label images spread over `labels_dir`. Throws if the directory
// has no label images.
std::unique_ptr<Segmenter> makeSimulatedSegmenter(const std::string& labels_dir,
                                                  const ClassSet& classes,
                                                  const synth::SimulatedCnnOptions& options = {});

}  // namespace semap::semantics

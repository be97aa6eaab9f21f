// The simulated CNN (synth/simulated_segmenter.h) for a sequence `semap synth` wrote, as a
// mapping session is handed it: what app/session_segmenter.h picks for such an input.
#pragma once

#include <filesystem>

#include "core/class_set.h"
#include "pipeline/mapping_session.h"
#include "synth/simulated_segmenter.h"

namespace semap::test {

inline pipeline::SessionSegmenter simulatedSegmenter(const std::filesystem::path& sequence) {
  ClassSet classes = loadClassSet((sequence / "classes.json").string());
  auto segmenter = synth::makeSimulatedSegmenter((sequence / "labels").string(), classes);
  return {std::move(segmenter), std::move(classes), "simulated"};
}

}  // namespace semap::test

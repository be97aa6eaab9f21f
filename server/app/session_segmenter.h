// Which segmenter a mapping session is handed: the simulated CNN for a synthetic sequence
// (or when asked for), else a model from models/. The pipeline only runs the one it is given.
#pragma once

#include <filesystem>
#include <string>

#include "pipeline/map_files.h"
#include "pipeline/mapping_options.h"
#include "pipeline/mapping_session.h"

namespace semap::app {

// A folder `semap synth` wrote: ground-truth labels and the class set they use.
bool isSyntheticSequence(const std::filesystem::path& input);

// The segmenter `options` names (MappingOptions::model, simulated, classes) for its input;
// `classes`, when given, instead of the class set the options name. Throws
// std::invalid_argument / std::runtime_error naming what is missing.
pipeline::SessionSegmenter makeSessionSegmenter(const pipeline::MappingOptions& options,
                                                const ClassSet* classes = nullptr);

// The segmenter that made a saved map (its recorded model: "simulated" or a model), or
// `model` when not empty, with the map's class set: for the evaluation's single-frame row.
pipeline::SessionSegmenter savedMapSegmenter(const pipeline::SavedMap& map,
                                             const std::string& model = {});

}  // namespace semap::app

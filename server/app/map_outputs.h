// The files a mapping session leaves behind (shared by `semap map` and `semap worker`):
// map.ply, map.drc, keyframes.json with keyframes/*.png, the SLAM files (slam_outputs.h),
// eval.json where the input has ground-truth labels, and report.json. Each written atomically.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/map_evaluation.h"
#include "pipeline/mapping_session.h"

namespace semap::app {

struct MapOutputs {
  nlohmann::json report;   // as written to report.json
  nlohmann::json summary;  // the short form `semap map` prints
  std::string table;       // the evaluation table; empty without ground truth

  // report.json's warnings, for the session's final status.
  std::vector<std::string> warnings() const {
    return report["warnings"].get<std::vector<std::string>>();
  }
};

// Each stage's latency (count, mean, percentiles): segmentation, fusion and keyframe-to-map
// per keyframe, the CRF per run.
nlohmann::json stageLatencies(const pipeline::MappingResult& result);

// The evaluation's headline figures, for report.json and the command's summary.
nlohmann::json evaluationSummary(const pipeline::MapEvaluation& evaluation);

// Writes every file of a mapping run into `directory`; report.json holds the run's options.
MapOutputs writeMapOutputs(const pipeline::MappingResult& result,
                           const pipeline::MappingOptions& options,
                           const std::filesystem::path& directory);

}  // namespace semap::app

// The files of a mapping session's output directory that tools read back: map.ply (the
// labelled points) and, for the evaluation, keyframes.json (camera, class set, each
// keyframe's name, frame and optimised Sim3 pose) with keyframes/<name>.png (each
// keyframe's own CNN labels, CV_8U, which double as previews). `semap eval map` recomputes
// eval.json from them.
#pragma once

#include <filesystem>
#include <vector>

#include "pipeline/map_evaluation.h"
#include "pipeline/mapping_session.h"

namespace semap::pipeline {

// Binary PLY: x y z, red green blue, label, confidence, crf_label, crf_confidence, keyframe;
// the class set in header comments ("class <index> <name>").
void writeMapPly(const MappingResult& result, const std::filesystem::path& file);
void writeKeyframeFiles(const MappingResult& result, const std::filesystem::path& directory);

struct SavedMap {
  std::vector<MappedPoint> points;
  std::vector<EvaluatedKeyframe> keyframes;
  PinholeCamera camera;
  ClassSet classes;
};
// Throws std::runtime_error naming the missing or malformed file.
SavedMap readSavedMap(const std::filesystem::path& directory);

}  // namespace semap::pipeline

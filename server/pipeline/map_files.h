// The files of a mapping session's output directory that tools read back: map.ply (the
// labelled points) and, for the evaluation, keyframes.json (the input, its camera and the
// rectified one, the model, the class set, each keyframe's name, frame and optimised Sim3
// pose, and every frame with a pose: index, name, keyframe, optimised Sim3 pose) with
// keyframes/<name>.png (each keyframe's own CNN labels, CV_8U, which double as previews).
// `semap eval map` recomputes eval.json from them and the input.
#pragma once

#include <filesystem>
#include <vector>

#include "pipeline/map_evaluation.h"
#include "pipeline/mapping_session.h"

namespace semap::pipeline {

// Binary PLY: x y z, red green blue, label, confidence, crf_label, crf_confidence, keyframe,
// dynamic (0 or 1); the class set in header comments ("class <index> <name>").
void writeMapPly(const MappingResult& result, const std::filesystem::path& file);
// `input` is the mapped input, recorded so that `semap eval map` can segment its frames.
void writeKeyframeFiles(const MappingResult& result, const std::filesystem::path& input,
                        const std::filesystem::path& directory);

struct SavedMap {
  std::vector<MappedPoint> points;
  std::vector<EvaluatedFrame> frames;
  std::filesystem::path input;
  PinholeCamera input_camera, camera;  // as given or assumed; rectified
  std::string model;                   // MappingResult::model
  ClassSet classes;
};
// What readSavedMap() gives back for a session's result, without the files.
SavedMap savedMapOf(const MappingResult& result, const std::filesystem::path& input);

// Throws std::runtime_error naming the missing or malformed file.
SavedMap readSavedMap(const std::filesystem::path& directory);

// The map against the label images in `labels_dir` (named as the input's frames): its
// labelled frames are segmented again by `segmenter` (the map's own model, for a fair
// comparison: app/session_segmenter.h), each by itself, for the single-frame row. Where motion
// masks lie beside the labels
// (`labels_dir`/../motion, as `semap synth --traffic` writes), dynamic-point detection too.
MapEvaluation evaluateSavedMap(const SavedMap& map, const std::filesystem::path& labels_dir,
                               semantics::Segmenter& segmenter);

}  // namespace semap::pipeline

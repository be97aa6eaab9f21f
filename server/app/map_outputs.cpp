#include "app/map_outputs.h"

#include "app/slam_outputs.h"
#include "core/atomic_file.h"
#include "map/draco_export.h"
#include "pipeline/map_evaluation.h"
#include "pipeline/map_files.h"

namespace semap::app {
namespace fs = std::filesystem;

namespace {

map::LabelledCloud labelledCloud(const pipeline::MappingResult& result) {
  map::LabelledCloud cloud;
  for (const pipeline::MappedPoint& p : result.points) {
    cloud.position.push_back(p.position);
    cloud.rgb.push_back(p.rgb);
    cloud.label.push_back(p.label);
    cloud.confidence.push_back(p.confidence);
    cloud.crf_label.push_back(p.crf_label);
    cloud.crf_confidence.push_back(p.crf_confidence);
  }
  return cloud;
}

nlohmann::json mappingReport(const pipeline::MappingResult& result,
                             const pipeline::MappingOptions& options,
                             const std::string& crf_schedule) {
  const int segmented = result.keyframes_segmented;
  return {{"segmenter", result.segmenter},
          {"class_set", result.classes.name},
          {"map_points", result.points.size()},
          {"keyframes_segmented", segmented},
          {"keyframes_failed", result.keyframes_failed},
          {"map_resets", result.map_resets},
          {"segmentation_ms_per_keyframe", result.segmentation.mean()},
          {"fusion_ms_per_keyframe", result.fusion.mean()},
          {"latency", stageLatencies(result)},
          {"median_depth", result.median_depth},
          {"crf",
           {{"ran", result.crf_ran},
            {"runs", result.crf_runs},
            {"schedule", crf_schedule},
            {"points_per_run", result.crf_run_points},
            // Bandwidths relative to the map's median depth need a map to resolve against.
            {"options", result.points.empty()
                            ? options.crf_options.toJson()
                            : options.crf_options.resolved(result.median_depth).toJson()},
            {"graph_ms", result.crf.graph_ms},
            {"iterations_ms", result.crf.iterations_ms},
            {"total_ms", result.crf.total_ms}}}};
}

}  // namespace

nlohmann::json stageLatencies(const pipeline::MappingResult& result) {
  return {{"segmentation", result.segmentation.toJson()},
          {"fusion", result.fusion.toJson()},
          {"keyframe_to_map", result.keyframe_to_map.toJson()},
          {"crf", result.crf_latency.toJson()}};
}

MapOutputs writeMapOutputs(const pipeline::MappingResult& result,
                           const pipeline::MappingOptions& options, const std::string& crf_schedule,
                           const fs::path& directory) {
  fs::create_directories(directory);
  MapOutputs out;
  out.report = writeSlamOutputs(result.slam, options.run.slam, directory);
  pipeline::writeMapPly(result, directory / "map.ply");
  pipeline::writeKeyframeFiles(result, directory);
  nlohmann::json warnings = out.report["warnings"];
  for (const std::string& w : result.warnings) warnings.push_back(w);
  // Draco has no empty point cloud (it encodes one it cannot decode): no file then.
  if (result.points.empty())
    warnings.push_back("the map is empty, so there is no map.drc");
  else
    map::writeDraco(directory / "map.drc", labelledCloud(result), result.classes);
  out.report["warnings"] = warnings;
  out.report["mapping"] = mappingReport(result, options, crf_schedule);
  out.summary = {{"output", directory.string()},         {"frames", out.report["frames"]},
                 {"keyframes", out.report["keyframes"]}, {"map_points", result.points.size()},
                 {"segmenter", result.segmenter},        {"warnings", warnings}};
  const fs::path labels = fs::path(options.run.input) / "labels";
  if (fs::is_directory(labels)) {
    const pipeline::MapEvaluation e =
        pipeline::evaluateMap(result.points, pipeline::evaluatedKeyframes(result),
                              result.slam.camera, result.classes.size(), labels);
    writeFileAtomically(directory / "eval.json", e.toJson(result.classes).dump(2) + "\n");
    out.report["evaluation"] = {{"pixels", e.pixels},
                                {"frames", e.frames},
                                {"single_pixel_avg", e.single.pixel_avg},
                                {"fused_pixel_avg", e.fused.pixel_avg},
                                {"crf_pixel_avg", e.crf.pixel_avg}};
    out.summary["evaluation"] = out.report["evaluation"];
    out.table = e.table(result.classes);
  }
  writeFileAtomically(directory / "report.json", out.report.dump(2) + "\n");
  return out;
}

}  // namespace semap::app

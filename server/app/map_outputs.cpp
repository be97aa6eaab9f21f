#include "app/map_outputs.h"

#include <algorithm>

#include "app/session_segmenter.h"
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
    cloud.dynamic.push_back(p.dynamic ? 1 : 0);
  }
  return cloud;
}

size_t dynamicPoints(const pipeline::MappingResult& result) {
  return static_cast<size_t>(
      std::count_if(result.points.begin(), result.points.end(),
                    [](const pipeline::MappedPoint& p) { return p.dynamic; }));
}

nlohmann::json mappingReport(const pipeline::MappingResult& result,
                             const pipeline::MappingOptions& options) {
  const int segmented = result.keyframes_segmented;
  return {{"segmenter", result.segmenter},
          {"class_set", result.classes.name},
          {"map_points", result.points.size()},
          {"keyframes_segmented", segmented},
          {"keyframes_failed", result.keyframes_failed},
          {"map_resets", result.map_resets},
          {"segmentation_ms_per_keyframe", result.segmentation.mean()},
          {"fusion_ms_per_keyframe", result.fusion.mean()},
          {"fusion_on_cpu", result.fusion_on_cpu},
          {"latency", stageLatencies(result)},
          {"median_depth", result.median_depth},
          {"dynamic_points", dynamicPoints(result)},
          {"crf",
           {{"ran", result.crf_ran},
            {"runs", result.crf_runs},
            {"points_per_run", result.crf_run_points},
            // Bandwidths relative to the map's median depth need a map to resolve against.
            {"options", result.points.empty()
                            ? options.crf_options.toJson()
                            : options.crf_options.resolved(result.median_depth).toJson()},
            {"on_cpu", result.crf.on_cpu},
            {"graph_ms", result.crf.graph_ms},
            {"iterations_ms", result.crf.iterations_ms},
            {"total_ms", result.crf.total_ms}}}};
}

}  // namespace

nlohmann::json evaluationSummary(const pipeline::MapEvaluation& e) {
  nlohmann::json summary = {{"pixels", e.pixels},
                            {"frames", e.frames},
                            {"single_pixel_avg", e.single.pixel_avg},
                            {"fused_pixel_avg", e.fused.pixel_avg},
                            {"crf_pixel_avg", e.crf.pixel_avg},
                            {"single_class_avg", e.single.class_avg},
                            {"fused_class_avg", e.fused.class_avg},
                            {"crf_class_avg", e.crf.class_avg}};
  if (e.ceiling) {
    summary["ceiling_pixel_avg"] = e.ceiling->pixel_avg;
    summary["ceiling_class_avg"] = e.ceiling->class_avg;
  }
  return summary;
}

nlohmann::json stageLatencies(const pipeline::MappingResult& result) {
  return {{"segmentation", result.segmentation.toJson()},
          {"fusion", result.fusion.toJson()},
          {"keyframe_to_map", result.keyframe_to_map.toJson()},
          {"crf", result.crf_latency.toJson()}};
}

MapOutputs writeMapOutputs(const pipeline::MappingResult& result,
                           const pipeline::MappingOptions& options, const fs::path& directory) {
  fs::create_directories(directory);
  MapOutputs out;
  out.report = writeSlamOutputs(result.slam, options.run.slam, directory);
  pipeline::writeMapPly(result, directory / "map.ply");
  pipeline::writeKeyframeFiles(result, options.run.input, directory);
  nlohmann::json warnings = out.report["warnings"];
  for (const std::string& w : result.warnings) warnings.push_back(w);
  // Draco has no empty point cloud (it encodes one it cannot decode): no file then.
  if (result.points.empty())
    warnings.push_back("the map is empty, so there is no map.drc");
  else
    map::writeDraco(directory / "map.drc", labelledCloud(result), result.classes);
  out.report["warnings"] = warnings;
  out.report["mapping"] = mappingReport(result, options);
  // Every option of the run, SLAM's included: `semap map --options report.json` repeats it.
  out.report["options"] = options.toJson();
  out.summary = {{"output", directory.string()},         {"frames", out.report["frames"]},
                 {"keyframes", out.report["keyframes"]}, {"map_points", result.points.size()},
                 {"segmenter", result.segmenter},        {"warnings", warnings}};
  const fs::path labels =
      !options.ground_truth.empty() ? options.ground_truth : fs::path(options.run.input) / "labels";
  if (!result.points.empty() && (!options.ground_truth.empty() || fs::is_directory(labels))) {
    const pipeline::SavedMap saved = pipeline::savedMapOf(result, options.run.input);
    const pipeline::MapEvaluation e =
        pipeline::evaluateSavedMap(saved, labels, *savedMapSegmenter(saved).segmenter);
    writeFileAtomically(directory / "eval.json", e.toJson(result.classes).dump(2) + "\n");
    out.report["evaluation"] = evaluationSummary(e);
    out.summary["evaluation"] = out.report["evaluation"];
    out.table = e.table(result.classes);
  }
  writeFileAtomically(directory / "report.json", out.report.dump(2) + "\n");
  return out;
}

}  // namespace semap::app

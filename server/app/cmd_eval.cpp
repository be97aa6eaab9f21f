// `semap eval traj | depth | labels | map`: trajectory error against ground truth, keyframe
// depth of a `semap slam` output against a sequence's true depth images, labelling metrics of
// predicted label images against ground-truth ones, and of a `semap map` output. A readable
// table on stdout, JSON with --json (and always on stdout with --json -).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/command.h"
#include "app/map_outputs.h"
#include "app/session_segmenter.h"
#include "core/atomic_file.h"
#include "core/class_set.h"
#include "core/media.h"
#include "eval/keyframe_depth.h"
#include "eval/label_metrics.h"
#include "eval/trajectory_error.h"
#include "map/ply.h"
#include "pipeline/map_files.h"

namespace semap::app {
namespace fs = std::filesystem;
namespace {

struct TrajArgs {
  std::string gt, est, align = "sim3", json;
  double max_dt_s = 0.02;
  int rpe_delta = 1;
};

struct DepthArgs {
  std::string slam_dir, gt, json;
  double max_dt_s = 0.02;
};

struct LabelArgs {
  std::string gt, pred, classes, json;
};

void emitJson(const nlohmann::json& value, const std::string& where) {
  if (where.empty()) return;
  if (where == "-") {
    std::cout << value.dump(2) << std::endl;
    return;
  }
  writeFileAtomically(where, value.dump(2) + "\n");
}

int runTraj(const TrajArgs& a) {
  const auto gt = eval::readTumTrajectory(a.gt);
  const auto est = eval::readTumTrajectory(a.est);
  eval::TrajectoryErrorOptions options;
  options.alignment = eval::alignmentFromName(a.align);
  options.max_dt_s = a.max_dt_s;
  options.rpe_delta = a.rpe_delta;
  const eval::TrajectoryError error = eval::evaluateTrajectory(est, gt, options);
  if (a.json != "-") {
    std::printf("poses %zu of %zu estimated, %zu ground truth; alignment %s (scale %.6g)\n",
                error.pairs, est.size(), gt.size(), a.align.c_str(),
                error.gt_from_estimate.scale());
    std::printf("ATE  rmse %.6f  mean %.6f  median %.6f  max %.6f  (%.3f %% of %.3f path)\n",
                error.ate_rmse_m, error.ate_mean_m, error.ate_median_m, error.ate_max_m,
                error.ground_truth_length_m > 0
                    ? 100 * error.ate_rmse_m / error.ground_truth_length_m
                    : 0.0,
                error.ground_truth_length_m);
    std::printf("RPE  translation rmse %.6f  rotation mean %.4f deg  (delta %d)\n",
                error.rpe_translation_rmse_m, error.rpe_rotation_mean_deg, a.rpe_delta);
  }
  emitJson(error.toJson(), a.json);
  return kExitOk;
}

nlohmann::json readJsonFile(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
}

// The depth image (TUM layout: depth.txt lists "timestamp file", 16-bit PNGs at 5000 per
// metre) nearest in time to each keyframe, in metres, into its true_depth; throws when one
// has none within max_dt_s.
void readTrueDepths(const fs::path& sequence, double max_dt_s,
                    std::vector<eval::KeyframeDepthInput>& keyframes) {
  const fs::path list = sequence / "depth.txt";
  std::ifstream in(list);
  if (!in) throw std::runtime_error("no depth.txt in " + sequence.string() + " (TUM layout)");
  std::vector<std::pair<double, std::string>> entries;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double t = 0;
    std::string name;
    if (!(fields >> t >> name))
      throw std::runtime_error(list.string() + ": bad line '" + line + "'");
    entries.emplace_back(t, name);
  }
  // TUM depth images hold 5000 units per metre.
  constexpr double kMetresPerUnit = 1.0 / 5000.0;
  for (eval::KeyframeDepthInput& keyframe : keyframes) {
    const double t = keyframe.t_s;
    const auto nearest = std::min_element(entries.begin(), entries.end(), [t](auto& a, auto& b) {
      return std::abs(a.first - t) < std::abs(b.first - t);
    });
    if (nearest == entries.end() || std::abs(nearest->first - t) > max_dt_s)
      throw std::runtime_error(list.string() + " has no depth image within " +
                               std::to_string(max_dt_s) + " s of keyframe time " +
                               std::to_string(t));
    const fs::path file = sequence / nearest->second;
    const cv::Mat raw = media::readImage(file, cv::IMREAD_UNCHANGED);
    if (raw.empty() || raw.type() != CV_16U)
      throw std::runtime_error(file.string() + ": not a 16-bit depth image");
    raw.convertTo(keyframe.true_depth, CV_32F, kMetresPerUnit);
  }
}

// Keyframe depth of a `semap slam` output (report.json's keyframe_list and camera,
// keyframes.txt, points.ply) against the sequence's depth images.
int runDepth(const DepthArgs& a) {
  const fs::path dir = a.slam_dir;
  const nlohmann::json report = readJsonFile(dir / "report.json");
  if (!report.contains("keyframe_list") || !report.contains("calibration"))
    throw std::runtime_error((dir / "report.json").string() +
                             " has no keyframe_list: not the output of `semap slam`");
  const PinholeCamera camera =
      PinholeCamera::fromJson(report.at("calibration").at("rectified_camera"));
  const std::vector<eval::TimedPose> poses = eval::readTumTrajectory(dir / "keyframes.txt");
  const nlohmann::json& list = report["keyframe_list"];
  if (list.size() != poses.size())
    throw std::runtime_error(dir.string() +
                             ": keyframes.txt and report.json list different keyframes");
  std::vector<eval::KeyframeDepthInput> keyframes;
  std::map<int, size_t> by_id;
  for (size_t i = 0; i < list.size(); ++i) {
    const int id = list[i].at("id").get<int>();
    // Both files list the keyframes in the same order; the timestamps must agree (the TUM
    // file holds microseconds).
    if (std::abs(list[i].at("timestamp").get<double>() - poses[i].t_s) > 1e-5)
      throw std::runtime_error(dir.string() + ": keyframe " + std::to_string(id) +
                               " has another time in keyframes.txt than in report.json");
    by_id[id] = i;
    keyframes.push_back({id, poses[i].t_s, poses[i].world_from_camera, {}, {}});
  }
  const map::PlyTable ply = map::readPly(dir / "points.ply");
  const auto x = ply.column("x"), y = ply.column("y"), z = ply.column("z"),
             keyframe = ply.column("keyframe");
  if (!x || !y || !z || !keyframe)
    throw std::runtime_error((dir / "points.ply").string() + ": needs x, y, z and keyframe");
  for (size_t row = 0; row < ply.rows(); ++row) {
    const auto it = by_id.find(static_cast<int>(ply.at(row, *keyframe)));
    if (it == by_id.end())
      throw std::runtime_error((dir / "points.ply").string() + ": a point of unknown keyframe " +
                               std::to_string(ply.at(row, *keyframe)));
    keyframes[it->second].points.emplace_back(ply.at(row, *x), ply.at(row, *y), ply.at(row, *z));
  }
  readTrueDepths(a.gt, a.max_dt_s, keyframes);
  const eval::DepthEvaluation e = eval::evaluateKeyframeDepth(keyframes, camera);
  if (a.json != "-") {
    std::printf(
        "keyframe   time s   points  compared  scale  (/ first)  within 2 %%  within 5 %%\n");
    const double first = e.keyframes.empty() ? 0 : e.keyframes.front().scale;
    for (const eval::KeyframeDepthError& k : e.keyframes)
      std::printf("%8d %8.3f %8d %9d %6.4f  (%7.4f)  %8.1f %%  %8.1f %%\n", k.id, k.t_s, k.points,
                  k.compared, k.scale, first > 0 ? k.scale / first : 0.0, 100 * k.within_2_percent,
                  100 * k.within_5_percent);
    std::printf(
        "scale drift (last / first) %.4f, spread (largest / smallest) %.4f; "
        "within 5 %% of the truth after each keyframe's scale: %.1f %%\n",
        e.scale_drift, e.scale_spread, 100 * e.within_5_percent);
  }
  emitJson(e.toJson(), a.json);
  return kExitOk;
}

cv::Mat readLabels(const fs::path& file) {
  cv::Mat image = media::readImage(file, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw std::runtime_error("cannot read label image " + file.string());
  if (image.type() != CV_8U)
    throw std::runtime_error(file.string() + ": expected an 8-bit single-channel label image");
  return image;
}

int runLabels(const LabelArgs& a) {
  const ClassSet classes = loadClassSet(a.classes);
  if (!fs::is_directory(a.gt)) throw std::runtime_error("not a directory: " + a.gt);
  if (!fs::is_directory(a.pred)) throw std::runtime_error("not a directory: " + a.pred);
  std::map<std::string, fs::path> truth;
  for (const auto& entry : fs::directory_iterator(a.gt))
    if (entry.path().extension() == ".png") truth[entry.path().stem().string()] = entry.path();
  eval::ConfusionMatrix confusion(classes.size());
  size_t images = 0, unmatched = 0;
  std::vector<fs::path> predictions;
  for (const auto& entry : fs::directory_iterator(a.pred))
    if (entry.path().extension() == ".png" && !entry.path().stem().string().ends_with("_overlay"))
      predictions.push_back(entry.path());
  std::sort(predictions.begin(), predictions.end());
  for (const fs::path& p : predictions) {
    const auto it = truth.find(p.stem().string());
    if (it == truth.end()) {
      ++unmatched;
      continue;
    }
    try {
      confusion.addImages(readLabels(it->second), readLabels(p));
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(p.string() + ": " + e.what());
    }
    ++images;
  }
  if (images == 0)
    throw std::runtime_error("no predicted label image in " + a.pred +
                             " has a ground-truth image of the same name in " + a.gt);
  const eval::LabelMetrics metrics = eval::computeMetrics(confusion);
  if (a.json != "-") {
    std::cout << images << " images"
              << (unmatched ? ", " + std::to_string(unmatched) + " without ground truth" : "")
              << ", class set " << classes.name << "\n"
              << eval::formatMetricsTable(metrics, classes);
  }
  nlohmann::json out = metrics.toJson(classes);
  out["images"] = images;
  out["class_set"] = classes.name;
  out["confusion"] = confusion.toJson(classes);
  emitJson(out, a.json);
  return kExitOk;
}

struct MapEvalArgs {
  std::string map_dir, gt, model;
  bool quiet = false;
};

// The semi-dense labelling table of a `semap map` output against label images named as the
// input's frames.
int runMapEval(const MapEvalArgs& a) {
  const pipeline::SavedMap m = pipeline::readSavedMap(a.map_dir);
  fs::path labels = a.gt;
  if (fs::is_directory(labels / "labels")) labels /= "labels";
  const pipeline::MapEvaluation e =
      pipeline::evaluateSavedMap(m, labels, *savedMapSegmenter(m, a.model).segmenter);
  if (!a.quiet) std::cerr << e.table(m.classes);
  const fs::path output = fs::path(a.map_dir) / "eval.json";
  writeFileAtomically(output, e.toJson(m.classes).dump(2) + "\n");
  nlohmann::json summary = evaluationSummary(e);
  summary["output"] = output.string();
  std::cout << summary.dump(2) << std::endl;
  return kExitOk;
}

}  // namespace

std::vector<Command> addEvalCommands(CLI::App& root) {
  CLI::App* group =
      root.add_subcommand("eval", "Evaluate trajectories (ATE/RPE), keyframe depth and labellings");
  addVersionFlag(*group);
  group->require_subcommand(1);

  auto traj = std::make_shared<TrajArgs>();
  CLI::App* t =
      group->add_subcommand("traj", "Trajectory error of TUM files: ATE after alignment, RPE");
  addVersionFlag(*t);
  t->add_option("--gt", traj->gt, "Ground-truth trajectory (TUM format)")
      ->required()
      ->check(CLI::ExistingFile);
  t->add_option("--est", traj->est, "Estimated trajectory (TUM format)")
      ->required()
      ->check(CLI::ExistingFile);
  t->add_option("--align", traj->align, "Alignment before ATE")
      ->capture_default_str()
      ->check(CLI::IsMember({"sim3", "se3", "none"}));
  t->add_option("--max-dt", traj->max_dt_s, "Timestamp association tolerance, seconds")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  t->add_option("--rpe-delta", traj->rpe_delta, "RPE between poses this many apart")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  t->add_option("--json", traj->json, "Also write JSON to this file ('-' = stdout only)");

  auto depth = std::make_shared<DepthArgs>();
  CLI::App* d = group->add_subcommand(
      "depth", "Keyframe depth of a `semap slam` output against a sequence's depth images");
  addVersionFlag(*d);
  d->add_option("slam", depth->slam_dir, "Output directory of `semap slam`")
      ->required()
      ->check(CLI::ExistingDirectory);
  d->add_option("--gt", depth->gt, "The input sequence (TUM layout with depth.txt and depth/)")
      ->required()
      ->check(CLI::ExistingDirectory);
  d->add_option("--max-dt", depth->max_dt_s, "Timestamp association tolerance, seconds")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  d->add_option("--json", depth->json, "Also write JSON to this file ('-' = stdout only)");

  auto labels = std::make_shared<LabelArgs>();
  CLI::App* l =
      group->add_subcommand("labels", "Labelling metrics of predicted vs true label images");
  addVersionFlag(*l);
  l->add_option("--gt", labels->gt, "Directory of ground-truth label PNGs")->required();
  l->add_option("--pred", labels->pred, "Directory of predicted label PNGs (same names)")
      ->required();
  l->add_option("--classes", labels->classes,
                "Class set: nyu13, camvid11, cityscapes19 or a JSON file")
      ->required();
  l->add_option("--json", labels->json, "Also write JSON to this file ('-' = stdout only)");

  auto map_eval = std::make_shared<MapEvalArgs>();
  CLI::App* me = group->add_subcommand(
      "map", "Labelling table of a semap map output: single frame, fused, CRF (eval.json)");
  addVersionFlag(*me);
  me->add_option("map", map_eval->map_dir, "Output directory of `semap map`")
      ->required()
      ->check(CLI::ExistingDirectory);
  me->add_option("--gt", map_eval->gt,
                 "Label images named as the input's frames, or a sequence with labels/")
      ->required();
  me->add_option("--model", map_eval->model,
                 "Segmenter for the single-frame row (default: the map's own model)");
  me->add_flag("-q,--quiet", map_eval->quiet, "No table on stderr");

  return {{"eval traj", t, [traj] { return runTraj(*traj); }},
          {"eval depth", d, [depth] { return runDepth(*depth); }},
          {"eval labels", l, [labels] { return runLabels(*labels); }},
          {"eval map", me, [map_eval] { return runMapEval(*map_eval); }}};
}

}  // namespace semap::app

#include "pipeline/map_files.h"

#include <fstream>
#include <map>
#include <set>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/media.h"
#include "map/ply.h"

namespace semap::pipeline {
namespace {

namespace fs = std::filesystem;

const char* const kMapColumns[] = {
    "x",        "y",      "z",          "red",       "green",
    "blue",     "label",  "confidence", "crf_label", "crf_confidence",
    "keyframe", "dynamic"};

nlohmann::json sim3Json(const Sim3& s) {
  return {
      {"translation", {s.translation().x(), s.translation().y(), s.translation().z()}},
      {"rotation_xyzw", {s.rotation().x(), s.rotation().y(), s.rotation().z(), s.rotation().w()}},
      {"scale", s.scale()}};
}

Sim3 sim3FromJson(const nlohmann::json& j) {
  const auto& t = j.at("translation");
  const auto& q = j.at("rotation_xyzw");
  return Sim3(Eigen::Quaterniond(q.at(3).get<double>(), q.at(0).get<double>(),
                                 q.at(1).get<double>(), q.at(2).get<double>()),
              Eigen::Vector3d(t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>()),
              j.at("scale").get<double>());
}

}  // namespace

void writeMapPly(const MappingResult& r, const fs::path& file) {
  map::PlyTable ply;
  for (const char* name : kMapColumns) {
    const std::string n = name;
    const bool byte = n == "red" || n == "green" || n == "blue" || n == "label" ||
                      n == "crf_label" || n == "dynamic";
    ply.properties.push_back({n, n == "keyframe" ? "int" : byte ? "uchar" : "float"});
  }
  ply.comments.push_back("semap map: semi-dense semantic map, world frame");
  ply.comments.push_back("class set " + r.classes.name);
  for (size_t c = 0; c < r.classes.size(); ++c)
    ply.comments.push_back("class " + std::to_string(c) + " " + r.classes.classes[c].name);
  ply.values.reserve(r.points.size() * ply.properties.size());
  for (const MappedPoint& p : r.points)
    ply.values.insert(
        ply.values.end(),
        {p.position.x(), p.position.y(), p.position.z(), double(p.rgb[0]), double(p.rgb[1]),
         double(p.rgb[2]), double(p.label), p.confidence, double(p.crf_label), p.crf_confidence,
         double(p.keyframe), p.dynamic ? 1.0 : 0.0});
  map::writePly(file, ply);
}

void writeKeyframeFiles(const MappingResult& r, const fs::path& input, const fs::path& directory) {
  fs::create_directories(directory / "keyframes");
  std::map<int, Sim3> pose_of;
  for (const auto& [keyframe, pose] : r.slam.system->keyframes())
    pose_of[keyframe->id] = pose.world_from_keyframe;
  nlohmann::json keyframes = nlohmann::json::array();
  for (const KeyframeLabels& k : r.keyframe_labels) {
    const auto pose = pose_of.find(k.keyframe);
    if (pose == pose_of.end()) continue;
    const fs::path image = directory / "keyframes" / (k.name + ".png");
    if (!media::writeImage(image, k.labels))
      throw std::runtime_error("cannot write " + image.string());
    nlohmann::json entry = sim3Json(pose->second);
    entry.update({{"id", k.keyframe}, {"frame", k.frame_index}, {"name", k.name}});
    keyframes.push_back(entry);
  }
  nlohmann::json frames = nlohmann::json::array();
  for (const EvaluatedFrame& f : evaluatedFrames(r)) {
    nlohmann::json entry = sim3Json(f.world_from_camera);
    entry.update({{"index", f.index}, {"name", f.name}, {"keyframe", f.keyframe}});
    frames.push_back(entry);
  }
  const nlohmann::json doc = {{"input", fs::absolute(input).string()},
                              {"input_camera", r.slam.calibration.camera.toJson()},
                              {"camera", r.slam.camera.toJson()},
                              {"model", r.model},
                              {"classes", r.classes.toJson()},
                              {"keyframes", keyframes},
                              {"frames", frames}};
  writeFileAtomically(directory / "keyframes.json", doc.dump(2) + "\n");
}

SavedMap savedMapOf(const MappingResult& r, const fs::path& input) {
  return {
      r.points, evaluatedFrames(r), fs::absolute(input), r.slam.calibration.camera, r.slam.camera,
      r.model,  r.classes};
}

SavedMap readSavedMap(const fs::path& directory) {
  SavedMap m;
  const fs::path json_file = directory / "keyframes.json";
  std::ifstream in(json_file);
  if (!in) throw std::runtime_error("cannot read " + json_file.string() + " (not a semap map?)");
  try {
    const nlohmann::json doc = nlohmann::json::parse(in);
    m.input = doc.at("input").get<std::string>();
    m.input_camera = PinholeCamera::fromJson(doc.at("input_camera"));
    m.camera = PinholeCamera::fromJson(doc.at("camera"));
    m.model = doc.at("model").get<std::string>();
    m.classes = ClassSet::fromJson(doc.at("classes"));
    for (const nlohmann::json& f : doc.at("frames"))
      m.frames.push_back({f.at("index").get<int>(), f.at("name").get<std::string>(),
                          f.at("keyframe").get<int>(), sim3FromJson(f)});
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(json_file.string() + ": " + e.what());
  }
  const map::PlyTable ply = map::readPly(directory / "map.ply");
  std::vector<size_t> column;
  for (const char* name : kMapColumns) {
    const auto c = ply.column(name);
    if (!c) throw std::runtime_error((directory / "map.ply").string() + ": no property " + name);
    column.push_back(*c);
  }
  m.points.resize(ply.rows());
  for (size_t i = 0; i < ply.rows(); ++i) {
    auto v = [&](int k) { return ply.at(i, column[static_cast<size_t>(k)]); };
    m.points[i] = {Eigen::Vector3f(float(v(0)), float(v(1)), float(v(2))),
                   {uint8_t(v(3)), uint8_t(v(4)), uint8_t(v(5))},
                   uint8_t(v(6)),
                   uint8_t(v(8)),
                   float(v(7)),
                   float(v(9)),
                   int(v(10)),
                   v(11) != 0};
  }
  return m;
}

MapEvaluation evaluateSavedMap(const SavedMap& m, const fs::path& labels_dir,
                               semantics::Segmenter& segmenter) {
  if (!fs::is_directory(labels_dir))
    throw std::runtime_error("no ground-truth label directory at " + labels_dir.string());
  const std::set<std::string> names = labelledFrames(m.frames, labels_dir);
  if (names.empty())
    throw std::runtime_error("no frame with a pose has a label image in " + labels_dir.string() +
                             " (names as the input's frames, .png)");
  const Rectifier rectifier(m.input_camera);
  const std::map<std::string, cv::Mat> single = segmentFrames(m.input, rectifier, segmenter, names);
  MapEvaluation e =
      evaluateMap(m.points, m.frames, rectifier, m.classes.size(), labels_dir, single);
  const fs::path motion_dir = labels_dir.parent_path() / "motion";
  if (fs::is_directory(motion_dir))
    e.motion = evaluateMotion(m.points, m.frames, rectifier, motion_dir);
  return e;
}

}  // namespace semap::pipeline

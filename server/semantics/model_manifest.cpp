#include "semantics/model_manifest.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/json_number.h"
#include "core/paths.h"

namespace semap::semantics {
namespace fs = std::filesystem;
namespace {

const std::set<std::string> kFormats = {"onnx", "torch", "caffe", "tensorflow"};

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw std::runtime_error("model manifest " + file.string() + ": " + what);
}

fs::path resolveFile(const fs::path& manifest, const std::string& model_name,
                     const std::string& name) {
  const fs::path relative(name);
  std::vector<fs::path> candidates;
  if (relative.is_absolute()) {
    candidates.push_back(relative);
  } else {
    candidates.push_back(manifest.parent_path() / relative);
    for (const fs::path& dir : modelSearchPath()) candidates.push_back(dir / model_name / relative);
  }
  for (const fs::path& c : candidates)
    if (fs::is_regular_file(c)) return c;
  std::string looked;
  for (const fs::path& c : candidates) looked += "\n  " + c.string();
  fail(manifest, "file '" + name + "' not found; looked in:" + looked);
}

std::array<double, 3> triple(const nlohmann::json& input, const char* key, double fallback,
                             const fs::path& file) {
  std::array<double, 3> out{fallback, fallback, fallback};
  if (!input.contains(key)) return out;
  const auto& v = input[key];
  if (v.is_number()) return {v.get<double>(), v.get<double>(), v.get<double>()};
  if (!v.is_array() || v.size() != 3)
    fail(file, std::string("input.") + key + " must be a number or [a, b, c]");
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) fail(file, std::string("input.") + key + " must hold numbers");
    out[i] = v[i].get<double>();
  }
  return out;
}

}  // namespace

ClassSet ModelManifest::channelSet() const {
  ClassSet set{name + " channels", {}};
  for (const std::string& c : output_channels) {
    const auto i = class_set.find(c);
    set.classes.push_back({c, i ? class_set.classes[*i].rgb : std::array<uint8_t, 3>{0, 0, 0}});
  }
  return set;
}

ClassRemap ModelManifest::remapTo(const ClassSet& target) const {
  const ClassSet channels = channelSet();
  if (const auto it = remaps.find(target.name); it != remaps.end())
    return ClassRemap(channels, target, it->second);
  if (const auto table = builtinRemapTable(class_set.name, target.name)) {
    std::map<std::string, std::string> usable;
    for (const auto& [from, to] : *table)
      if (channels.find(from)) usable[from] = to;
    return ClassRemap(channels, target, usable);
  }
  if (target.name == class_set.name) return ClassRemap::byName(channels, target);
  std::string known = class_set.name;
  for (const auto& [set_name, table] : remaps) known += ", " + set_name;
  throw std::runtime_error("model '" + name + "' cannot produce class set '" + target.name +
                           "' (it produces: " + known + ")");
}

ModelManifest loadManifest(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read model manifest " + file.string());
  std::ostringstream text;
  text << in.rdbuf();
  return parseManifest(text.str(), file);
}

ModelManifest parseManifest(std::string_view text, const fs::path& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    fail(file, std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object()) fail(file, "expected a JSON object");
  ModelManifest m;
  m.manifest_file = file;
  try {
    m.name = j.value("name", file.parent_path().filename().string());
    m.format = j.at("format").get<std::string>();
    if (!kFormats.contains(m.format))
      fail(file, "unknown format '" + m.format + "' (known: onnx, torch, caffe, tensorflow)");
    const auto& files = j.at("files");
    m.model_file = resolveFile(file, m.name, files.at("model").get<std::string>());
    if (m.format == "caffe" || m.format == "tensorflow") {
      if (!files.contains("config")) fail(file, m.format + " models need files.config");
    }
    if (files.contains("config"))
      m.config_file = resolveFile(file, m.name, files["config"].get<std::string>());

    const auto& input = j.at("input");
    // Network input sizes: 8 pixels is the smallest a stride-8 network takes.
    m.input_width = jsonInt(input.at("width"), "input.width", 8, 8192);
    m.keep_aspect = input.value("keep_aspect", false);
    m.input_height =
        m.keep_aspect ? jsonIntOr(input, "height", 0, 0, 8192)
                      : jsonInt(input.at("height"), "input.height (or set keep_aspect)", 8, 8192);
    m.size_multiple = jsonIntOr(input, "size_multiple", 8, 1, 256);
    m.scale = input.value("scale", 1.0);
    if (!std::isfinite(m.scale) || m.scale == 0) fail(file, "input.scale must be finite, not 0");
    m.mean = triple(input, "mean", 0.0, file);
    m.stddev = triple(input, "std", 1.0, file);
    for (double mean : m.mean)
      if (!std::isfinite(mean)) fail(file, "input.mean must be finite");
    for (double s : m.stddev)
      if (!(s > 0) || !std::isfinite(s)) fail(file, "input.std must be positive and finite");
    const std::string order = input.value("channel_order", "RGB");
    if (order != "RGB" && order != "BGR") fail(file, "input.channel_order must be RGB or BGR");
    m.rgb = order == "RGB";

    const std::string set_name = j.at("class_set").get<std::string>();
    const auto set = builtinClassSet(set_name);
    if (!set) fail(file, "unknown class set '" + set_name + "'");
    m.class_set = *set;
    m.output_channels = j.at("output_channels").get<std::vector<std::string>>();
    if (m.output_channels.empty()) fail(file, "output_channels is empty");
    size_t known = 0;
    for (const std::string& c : m.output_channels) known += m.class_set.find(c).has_value();
    if (known == 0) fail(file, "no output channel is a class of " + set_name);
    if (j.contains("remap")) {
      for (const auto& [target, table] : j["remap"].items()) {
        if (!builtinClassSet(target)) fail(file, "remap to unknown class set '" + target + "'");
        m.remaps[target] = table.get<std::map<std::string, std::string>>();
        ClassRemap(m.channelSet(), *builtinClassSet(target), m.remaps[target]);  // validates names
      }
    }
  } catch (const nlohmann::json::exception& e) {
    fail(file, e.what());
  } catch (const std::invalid_argument& e) {
    fail(file, e.what());
  }
  return m;
}

ModelManifest findModel(const std::string& name_or_path) {
  const fs::path direct(name_or_path);
  if (fs::is_regular_file(direct)) return loadManifest(direct);
  if (fs::is_directory(direct) && fs::is_regular_file(direct / "manifest.json"))
    return loadManifest(direct / "manifest.json");
  std::string looked;
  for (const fs::path& dir : modelSearchPath()) {
    const fs::path candidate = dir / name_or_path / "manifest.json";
    if (fs::is_regular_file(candidate)) return loadManifest(candidate);
    looked += "\n  " + candidate.string();
  }
  throw std::runtime_error("no model '" + name_or_path + "'; looked for:" + looked);
}

std::vector<ModelListing> listModels() {
  std::map<std::string, ModelListing> found;
  for (const fs::path& dir : modelSearchPath()) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const fs::path manifest = entry.path() / "manifest.json";
      const std::string name = entry.path().filename().string();
      if (found.contains(name) || !fs::is_regular_file(manifest)) continue;
      ModelListing listing{name, std::nullopt, ""};
      try {
        listing.manifest = loadManifest(manifest);
      } catch (const std::exception& e) {
        listing.error = e.what();
      }
      found.emplace(name, std::move(listing));
    }
  }
  std::vector<ModelListing> out;
  for (auto& [name, listing] : found) out.push_back(std::move(listing));
  return out;
}

}  // namespace semap::semantics

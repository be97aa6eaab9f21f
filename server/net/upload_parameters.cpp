#include "net/upload_parameters.h"

#include <algorithm>
#include <cctype>

#include "core/calibration.h"
#include "core/class_set.h"
#include "core/paths.h"

namespace semap::net {
namespace {

int integer(const std::string& name, const std::string& text, int minimum) {
  size_t used = 0;
  int value = 0;
  try {
    value = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || used == 0 || value < minimum)
    throw BadUploadParameter(name + " must be an integer of at least " + std::to_string(minimum));
  return value;
}

}  // namespace

service::UploadRequest parseUploadParameters(const std::map<std::string, std::string>& p) {
  for (const auto& entry : p) {
    const std::string& key = entry.first;
    if (std::find_if(std::begin(kUploadParameters), std::end(kUploadParameters),
                     [&](const char* name) { return key == name; }) == std::end(kUploadParameters))
      throw BadUploadParameter("unknown parameter '" + key + "'");
  }
  const auto get = [&](const char* key) { return p.contains(key) ? p.at(key) : std::string(); };
  service::UploadRequest r;
  r.name = get("name");
  r.crf = get("crf");
  if (p.contains("crf") && r.crf != "final" && r.crf != "periodic" && r.crf != "off")
    throw BadUploadParameter("crf must be final, periodic or off");
  if (p.contains("crf_every")) r.crf_every = integer("crf_every", p.at("crf_every"), 1);
  if (p.contains("max_frames")) r.max_frames = integer("max_frames", p.at("max_frames"), 0);
  r.classes = get("classes");
  if (p.contains("classes") && !builtinClassSet(r.classes))
    throw BadUploadParameter("unknown class set '" + r.classes + "'");
  r.model = get("model");
  if (p.contains("model") && !isPlainName(r.model))
    throw BadUploadParameter("model must be a model's name");
  r.calibration = get("calibration");
  if (!r.calibration.empty() && r.calibration.front() != '{') {
    const std::vector<std::string> presets = calibrationPresets();
    if (std::find(presets.begin(), presets.end(), r.calibration) == presets.end())
      throw BadUploadParameter(
          "calibration must be a JSON object or a preset (tum-fr1, tum-fr2, tum-fr3)",
          "bad_calibration");
  }
  return r;
}

}  // namespace semap::net

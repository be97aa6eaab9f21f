#include "core/class_set.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "core/json_number.h"

namespace semap {
namespace {

// nyu13 colours from the paper's table, as fractions of full intensity.
struct FractionalColour {
  const char* name;
  double r, g, b;
};
constexpr FractionalColour kNyu13[] = {
    {"bed", 0.161, 0.416, 0.42},      {"books", 0.882, 0.235, 0.207},
    {"ceiling", 0.267, 0.137, 0.741}, {"chair", 0.047, 0.22, 0.957},
    {"floor", 0.781, 0.781, 0.91},    {"furniture", 0.91, 0.278, 0.161},
    {"objects", 0.898, 0.212, 0.447}, {"painting", 0.125, 0.173, 0.506},
    {"sofa", 0.812, 0.651, 0.49},     {"table", 0.427, 0.93, 0.165},
    {"tv", 0.98, 0.8, 0.157},         {"wall", 0.518, 0.518, 0.518},
    {"window", 0.373, 0.973, 0.984},
};

ClassSet nyu13() {
  ClassSet set{"nyu13", {}};
  for (const auto& c : kNyu13)
    set.classes.push_back({c.name,
                           {static_cast<uint8_t>(std::lround(c.r * 255)),
                            static_cast<uint8_t>(std::lround(c.g * 255)),
                            static_cast<uint8_t>(std::lround(c.b * 255))}});
  return set;
}

// SegNet's CamVid order and palette; CamVid annotations use 11 for void.
ClassSet camvid11() {
  return {"camvid11",
          {{"sky", {128, 128, 128}},
           {"building", {128, 0, 0}},
           {"pole", {192, 192, 128}},
           {"road", {128, 64, 128}},
           {"pavement", {60, 40, 222}},
           {"tree", {128, 128, 0}},
           {"sign", {192, 128, 128}},
           {"fence", {64, 64, 128}},
           {"car", {64, 0, 128}},
           {"pedestrian", {64, 64, 0}},
           {"bicyclist", {0, 128, 192}}}};
}

// Cityscapes' 19 evaluation classes in trainId order, with the official colours.
ClassSet cityscapes19() {
  return {"cityscapes19",
          {{"road", {128, 64, 128}},
           {"sidewalk", {244, 35, 232}},
           {"building", {70, 70, 70}},
           {"wall", {102, 102, 156}},
           {"fence", {190, 153, 153}},
           {"pole", {153, 153, 153}},
           {"traffic light", {250, 170, 30}},
           {"traffic sign", {220, 220, 0}},
           {"vegetation", {107, 142, 35}},
           {"terrain", {152, 251, 152}},
           {"sky", {70, 130, 180}},
           {"person", {220, 20, 60}},
           {"rider", {255, 0, 0}},
           {"car", {0, 0, 142}},
           {"truck", {0, 0, 70}},
           {"bus", {0, 60, 100}},
           {"train", {0, 80, 100}},
           {"motorcycle", {0, 0, 230}},
           {"bicycle", {119, 11, 32}}}};
}

}  // namespace

std::optional<uint8_t> ClassSet::find(std::string_view class_name) const {
  for (size_t i = 0; i < classes.size(); ++i)
    if (classes[i].name == class_name) return static_cast<uint8_t>(i);
  return std::nullopt;
}

uint8_t ClassSet::index(std::string_view class_name) const {
  if (const auto i = find(class_name)) return *i;
  throw std::invalid_argument("class set '" + name + "' has no class '" + std::string(class_name) +
                              "'");
}

nlohmann::json ClassSet::toJson() const {
  nlohmann::json list = nlohmann::json::array();
  for (const ClassInfo& c : classes)
    list.push_back({{"name", c.name}, {"color", {c.rgb[0], c.rgb[1], c.rgb[2]}}});
  return {{"name", name}, {"classes", list}};
}

ClassSet ClassSet::fromJson(const nlohmann::json& json) {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("class set JSON: " + what);
  };
  if (!json.is_object()) fail("expected an object");
  ClassSet set;
  if (!json.contains("name") || !json["name"].is_string()) fail("\"name\" must be a string");
  set.name = json["name"];
  if (!json.contains("classes") || !json["classes"].is_array())
    fail("\"classes\" must be an array");
  const auto& list = json["classes"];
  if (list.empty()) fail("\"classes\" is empty");
  if (list.size() >= kVoid) fail("more than 254 classes");
  std::set<std::string> seen;
  for (size_t i = 0; i < list.size(); ++i) {
    const auto& entry = list[i];
    const std::string where = "classes[" + std::to_string(i) + "]";
    if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string())
      fail(where + ".name must be a string");
    ClassInfo info{entry["name"], {}};
    if (info.name.empty()) fail(where + ".name is empty");
    // Names go into one-line places: PLY header comments, CSV-like tables, log lines.
    if (std::any_of(info.name.begin(), info.name.end(),
                    [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; }))
      fail(where + ".name holds a control character");
    if (!seen.insert(info.name).second) fail("duplicate class '" + info.name + "'");
    if (entry.contains("color")) {
      const auto& colour = entry["color"];
      if (!colour.is_array() || colour.size() != 3) fail(where + ".color must be [r, g, b]");
      for (int k = 0; k < 3; ++k)
        info.rgb[k] =
            static_cast<uint8_t>(jsonInt(colour[k], "class set JSON: " + where + ".color", 0, 255));
    }
    set.classes.push_back(std::move(info));
  }
  return set;
}

std::optional<ClassSet> builtinClassSet(std::string_view name) {
  if (name == "nyu13") return nyu13();
  if (name == "camvid11") return camvid11();
  if (name == "cityscapes19") return cityscapes19();
  return std::nullopt;
}

std::vector<std::string> builtinClassSetNames() { return {"nyu13", "camvid11", "cityscapes19"}; }

ClassSet loadClassSet(const std::string& name_or_path) {
  if (auto builtin = builtinClassSet(name_or_path)) return *builtin;
  std::ifstream in(name_or_path);
  if (!in)
    throw std::invalid_argument("unknown class set '" + name_or_path +
                                "' (built-in: nyu13, camvid11, cityscapes19; or a JSON file)");
  try {
    return ClassSet::fromJson(nlohmann::json::parse(in));
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(name_or_path + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(name_or_path + ": " + e.what());
  }
}

}  // namespace semap

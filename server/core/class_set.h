// Class sets are data: an ordered list of class names with display colours. Label images
// store the class index; any index >= size() (conventionally 255, or CamVid's 11) is void
// and ignored by metrics. Built-in sets: nyu13 (the paper's colours), camvid11 (SegNet's
// order and colours), cityscapes19; others load from JSON.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace semap {

struct ClassInfo {
  std::string name;
  std::array<uint8_t, 3> rgb{};  // display colour
};

struct ClassSet {
  std::string name;  // "nyu13", "camvid11", ...
  std::vector<ClassInfo> classes;

  static constexpr uint8_t kVoid = 255;  // the void label semap writes

  size_t size() const { return classes.size(); }
  // Index of the class called `class_name`, or nullopt.
  std::optional<uint8_t> find(std::string_view class_name) const;
  // Like find(), but throws std::invalid_argument naming the set when there is no such class.
  uint8_t index(std::string_view class_name) const;
  bool isVoid(uint32_t label) const { return label >= classes.size(); }

  // {"name": ..., "classes": [{"name": ..., "color": [r, g, b]}, ...]}
  nlohmann::json toJson() const;
  // Throws std::invalid_argument with the offending field for malformed input, an empty set,
  // more than 254 classes, duplicate names, names with control characters or colours outside
  // 0..255.
  static ClassSet fromJson(const nlohmann::json& json);
};

// A built-in set by name, or nullopt.
std::optional<ClassSet> builtinClassSet(std::string_view name);
std::vector<std::string> builtinClassSetNames();
// A built-in name or a JSON file's path; throws naming the problem.
ClassSet loadClassSet(const std::string& name_or_path);

}  // namespace semap

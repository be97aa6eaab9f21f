#include "semantics/class_remap.h"

#include <stdexcept>

namespace semap::semantics {

ClassRemap::ClassRemap(const ClassSet& source, const ClassSet& target,
                       const std::map<std::string, std::string>& table)
    : target_(target), mapping_(source.size(), -1) {
  for (const auto& [from, to] : table) {
    const auto s = source.find(from);
    if (!s)
      throw std::invalid_argument("class remap: '" + from + "' is not a class of " + source.name);
    const auto t = target.find(to);
    if (!t)
      throw std::invalid_argument("class remap: '" + to + "' is not a class of " + target.name);
    mapping_[*s] = *t;
  }
}

ClassRemap ClassRemap::byName(const ClassSet& source, const ClassSet& target) {
  std::map<std::string, std::string> table;
  for (const ClassInfo& c : source.classes)
    if (target.find(c.name)) table[c.name] = c.name;
  return ClassRemap(source, target, table);
}

std::optional<std::map<std::string, std::string>> builtinRemapTable(const std::string& from,
                                                                    const std::string& to) {
  // Cityscapes onto CamVid: the classes that mean the same on a street (truck, bus and train
  // are cars; rider, motorcycle and bicycle are bicyclists; wall is fence, terrain is tree).
  if (from == "cityscapes19" && to == "camvid11")
    return std::map<std::string, std::string>{{"road", "road"},
                                              {"sidewalk", "pavement"},
                                              {"building", "building"},
                                              {"wall", "fence"},
                                              {"fence", "fence"},
                                              {"pole", "pole"},
                                              {"traffic light", "sign"},
                                              {"traffic sign", "sign"},
                                              {"vegetation", "tree"},
                                              {"terrain", "tree"},
                                              {"sky", "sky"},
                                              {"person", "pedestrian"},
                                              {"rider", "bicyclist"},
                                              {"car", "car"},
                                              {"truck", "car"},
                                              {"bus", "car"},
                                              {"train", "car"},
                                              {"motorcycle", "bicyclist"},
                                              {"bicycle", "bicyclist"}};
  return std::nullopt;
}

}  // namespace semap::semantics

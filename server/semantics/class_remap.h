// Remapping class probabilities from one class set into another by a table of names
// (docs/architecture.md §5): the probability of a target class is the sum over the source classes
// mapped to it; source classes mapped to nothing are dropped and the rest renormalised.
// Example: Cityscapes road -> CamVid road, truck/bus/train -> car, unlabeled -> (dropped).
#pragma once

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/class_set.h"

namespace semap::semantics {

class ClassRemap {
 public:
  // `table`: source class name -> target class name. Throws std::invalid_argument naming an
  // entry whose source is not in `source` or whose target is not in `target`.
  ClassRemap(const ClassSet& source, const ClassSet& target,
             const std::map<std::string, std::string>& table);
  // Every source class to the target class of the same name (the identity for equal sets).
  static ClassRemap byName(const ClassSet& source, const ClassSet& target);

  const ClassSet& target() const { return target_; }
  // For each source index, the target index, or -1 if dropped.
  const std::vector<int>& mapping() const { return mapping_; }

 private:
  ClassSet target_;
  std::vector<int> mapping_;
};

// A built-in table between two sets (cityscapes19 -> camvid11), or nullopt.
std::optional<std::map<std::string, std::string>> builtinRemapTable(const std::string& from,
                                                                    const std::string& to);

}  // namespace semap::semantics

// Class-set JSON (`--classes FILE`): an accepted set has 1..254 distinct, non-empty names,
// survives its own JSON, and finds each class by name.
#include <nlohmann/json.hpp>
#include <set>

#include "core/class_set.h"
#include "fuzz_check.h"

using namespace semap;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json json = nlohmann::json::parse(fuzz::text(data, size), nullptr, false);
  if (json.is_discarded()) return 0;
  ClassSet set;
  try {
    set = ClassSet::fromJson(json);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz::check(set.size() >= 1 && set.size() < ClassSet::kVoid, "class count out of range");
  std::set<std::string> names;
  for (size_t i = 0; i < set.size(); ++i) {
    fuzz::check(!set.classes[i].name.empty(), "empty class name accepted");
    for (const char c : set.classes[i].name)
      fuzz::check(static_cast<unsigned char>(c) >= 0x20 && c != 0x7f,
                  "a class name with a control character accepted");
    fuzz::check(names.insert(set.classes[i].name).second, "duplicate class name accepted");
    fuzz::check(set.find(set.classes[i].name) == i, "find() does not return the class's index");
    fuzz::check(!set.isVoid(static_cast<uint32_t>(i)), "a class is void");
  }
  const ClassSet again = ClassSet::fromJson(set.toJson());
  fuzz::check(again.name == set.name && again.size() == set.size(), "round trip changed the set");
  for (size_t i = 0; i < set.size(); ++i)
    fuzz::check(
        again.classes[i].name == set.classes[i].name && again.classes[i].rgb == set.classes[i].rgb,
        "round trip changed a class");
  return 0;
}

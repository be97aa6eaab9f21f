#include "pipeline/mapping_options.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/json_fields.h"

namespace semap::pipeline {

CrfSchedule crfScheduleFromName(const std::string& name) {
  for (const auto& [schedule, schedule_name] : kCrfScheduleNames)
    if (name == schedule_name) return schedule;
  throw std::invalid_argument("CRF schedule must be final, periodic or off, not '" + name + "'");
}

nlohmann::json MappingOptions::toJson() const { return json_fields::toJson(*this); }

MappingOptions MappingOptions::fromJson(const nlohmann::json& json) {
  MappingOptions options;
  json_fields::fromJson(json, options);
  options.run.slam.validate();
  options.motion.validate();
  if (options.crf_every < 1) throw std::invalid_argument("options: crf_every must be at least 1");
  if (options.fusion_history < 0 || options.motion_views < 0)
    throw std::invalid_argument("options: fusion_history and motion_views must not be negative");
  return options;
}

MappingOptions MappingOptions::fromFile(const std::filesystem::path& file) {
  return json_fields::fromOptionsOrReportFile(file, fromJson);
}

}  // namespace semap::pipeline

#include "app/serve_options.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/json_fields.h"

namespace semap::app {

ServeOptions::ServeOptions() {
  sessions.data_dir = "data";
  sessions.demo = true;
  // A worker that runs for half a day or takes more than 16 GiB of address space is stuck or
  // runaway; VGA clips map at tens of frames per second in well under 2 GiB.
  sessions.worker.max_seconds = 12 * 3600;
  sessions.worker.memory_bytes = 16ull << 30;
}

void ServeOptions::validate() const {
  server.validate();
  sessions.validate();
  if (max_subscribers < 1) throw std::invalid_argument("options: max_subscribers must be positive");
}

nlohmann::json ServeOptions::toJson() const { return json_fields::toJson(*this); }

ServeOptions ServeOptions::fromJson(const nlohmann::json& json) {
  return json_fields::validatedFromJson<ServeOptions>(json);
}

ServeOptions ServeOptions::fromFile(const std::filesystem::path& file) {
  return json_fields::fromFile(file, [](const nlohmann::json& json) { return fromJson(json); });
}

}  // namespace semap::app

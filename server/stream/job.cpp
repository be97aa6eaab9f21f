#include "stream/job.h"

#include <stdexcept>

namespace semap::stream {

nlohmann::json Job::toJson() const {
  nlohmann::json out = {{"id", id},
                        {"name", name},
                        {"input", input.string()},
                        {"calibration", calibration},
                        {"model", model},
                        {"simulated", simulated},
                        {"classes", classes},
                        {"crf", crf},
                        {"crf_every", crf_every},
                        {"max_frames", max_frames},
                        {"device", device},
                        {"synthesize", synthesize},
                        {"synthesize_frames", synthesize_frames}};
  if (live) out["live"] = {{"width", live->width}, {"height", live->height}, {"fps", live->fps}};
  return out;
}

Job Job::fromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("job: not a JSON object");
  Job job;
  try {
    job.id = j.at("id").get<std::string>();
    job.name = j.value("name", "");
    job.input = j.at("input").get<std::string>();
    job.calibration = j.value("calibration", "");
    job.model = j.value("model", "");
    job.simulated = j.value("simulated", false);
    job.classes = j.value("classes", "");
    job.crf = j.value("crf", "final");
    job.crf_every = j.value("crf_every", 10);
    job.max_frames = j.value("max_frames", 0);
    job.device = j.value("device", "");
    job.synthesize = j.value("synthesize", false);
    job.synthesize_frames = j.value("synthesize_frames", 200);
    if (j.contains("live") && !j.at("live").is_null()) {
      const nlohmann::json& l = j.at("live");
      job.live = Live{l.at("width").get<int>(), l.at("height").get<int>(), l.value("fps", 15.0)};
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("job: ") + e.what());
  }
  job.validate();
  return job;
}

void Job::validate() const {
  if (id.empty()) throw std::invalid_argument("job: no id");
  if (input.empty()) throw std::invalid_argument("job: no input");
  pipeline::crfScheduleFromName(crf);
  if (crf_every < 1) throw std::invalid_argument("job: crf_every must be at least 1");
  if (max_frames < 0) throw std::invalid_argument("job: max_frames must not be negative");
  if (synthesize_frames < 10) throw std::invalid_argument("job: synthesize_frames below 10");
  if (live && (live->width < 16 || live->height < 16 || live->width > 8192 || live->height > 8192))
    throw std::invalid_argument("job: a live frame size must be within 16 to 8192 pixels a side");
  if (live && !(live->fps > 0 && live->fps <= 240))
    throw std::invalid_argument("job: a live camera's fps must be in (0, 240]");
  if (simulated && !model.empty())
    throw std::invalid_argument("job: a model and the simulated CNN exclude each other");
}

pipeline::MappingOptions Job::mappingOptions() const {
  pipeline::MappingOptions o;
  o.run.input = input;
  o.run.calibration = calibration;
  o.run.max_frames = max_frames;
  o.model = model;
  o.simulated = simulated;
  o.classes = classes;
  o.crf = pipeline::crfScheduleFromName(crf);
  o.crf_every = crf_every;
  o.device = device;
  return o;
}

}  // namespace semap::stream

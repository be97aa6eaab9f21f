#include "stream/job.h"

#include <stdexcept>

namespace semap::stream {

nlohmann::json Job::toJson() const {
  return {{"id", id},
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

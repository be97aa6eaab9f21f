// What one mapping session is asked to do, as the server stores it and a worker reads it
// (job.json in the session's directory). The server checks a job before queueing it, so a
// worker fails only on what cannot be known without running it.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "pipeline/mapping_session.h"

namespace semap::stream {

struct Job {
  std::string id;               // the session's id
  std::string name;             // shown to users; defaults to the upload's file name
  std::filesystem::path input;  // the uploaded video, or a folder (the demo's sequence)
  std::string calibration;      // a preset name or a calib.json path; empty: see resolveCalibration
  std::string model;            // empty: the default (simulated CNN for synthetic folders)
  bool simulated = false;
  std::string classes;        // class set name; empty: the model's
  std::string crf = "final";  // final | periodic | off
  int crf_every = 10;
  int max_frames = 0;  // 0 = all
  std::string device;  // Vulkan device selector for the worker
  // Render a synthetic indoor sequence into `input` first, unless one is there (the demo).
  bool synthesize = false;
  int synthesize_frames = 200;  // the demo's length: mapped within a minute on two cores
  // A live session: frames come from the worker's socket (stream/live_source.h) and are
  // recorded into `input`, from which the session can later be resumed as a file.
  struct Live {
    int width = 0, height = 0;
    double fps = 15;  // nominal, for the recording
  };
  std::optional<Live> live;

  nlohmann::json toJson() const;
  // Throws std::invalid_argument naming the bad field.
  static Job fromJson(const nlohmann::json& json);
  // Throws std::invalid_argument naming the bad field (schedule, CRF period, frame limit).
  void validate() const;
  pipeline::MappingOptions mappingOptions() const;
};

}  // namespace semap::stream

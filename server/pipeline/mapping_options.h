// Every option of a mapping session (pipeline/mapping_session.h) in one struct, saved whole
// in report.json and read back by `semap map --options`, so that a run can be repeated.
#pragma once

#include <array>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>

#include "gpu/crf/crf_options.h"
#include "gpu/crf/dense_crf.h"
#include "map/gpu_semantic_map.h"
#include "map/motion_check.h"
#include "map/normals.h"
#include "slam/slam_runner.h"

namespace semap::pipeline {

enum class CrfSchedule { Final, Periodic, Off };
inline constexpr std::array<std::pair<CrfSchedule, const char*>, 3> kCrfScheduleNames{
    {{CrfSchedule::Final, "final"},
     {CrfSchedule::Periodic, "periodic"},
     {CrfSchedule::Off, "off"}}};
// "final", "periodic" or "off"; throws std::invalid_argument otherwise.
CrfSchedule crfScheduleFromName(const std::string& name);

// What a periodic CRF run covers, as the command line and the options file name it.
inline constexpr std::array<std::pair<map::GpuSemanticMap::CrfScope, const char*>, 2>
    kCrfScopeNames{{{map::GpuSemanticMap::CrfScope::NewRegion, "changed"},
                    {map::GpuSemanticMap::CrfScope::WholeMap, "whole"}}};

struct MappingOptions {
  slam::SlamRunOptions run;  // input, calibration, SLAM options, frame limit
  // The segmenter (made from these three by app/session_segmenter.h): a model name or
  // manifest; empty = the simulated CNN where the input is a synthetic sequence
  // (INPUT/labels and INPUT/classes.json), else semantics::kDefaultModel.
  std::string model;
  bool simulated = false;  // the simulated CNN, whatever the input (needs INPUT/labels)
  std::string classes;     // class set name or file; empty = the model's or the sequence's
  CrfSchedule crf = CrfSchedule::Final;
  int crf_every = 10;  // keyframes between two CRF runs for Periodic
  // What a periodic run covers (map/crf_region.h); the final run covers the whole map.
  map::GpuSemanticMap::CrfScope periodic_crf_scope = map::GpuSemanticMap::CrfScope::NewRegion;
  // Earlier keyframes whose scores are fused into a new keyframe's points too. A keyframe's
  // scores go into every point already in the map that it sees, so without this a point
  // hears only its own keyframe and the later ones.
  int fusion_history = 4;
  // Moving points: each keyframe's points are checked against the inverse depth of this many
  // keyframes before it (map/motion_check.h); 0 = every point static.
  int motion_views = 3;
  // A keyframe joins the map once the next one can show which of its points moved (a car
  // ahead of the camera is seen through only from later keyframes). False, as for a live
  // camera: at once, checked against the keyframes before it only, a keyframe interval sooner.
  bool motion_waits_for_next = true;
  map::MotionCheckOptions motion;
  gpu::crf::CrfOptions crf_options;  // bandwidths 0 = relative to the map's median depth
  // Where the CRF runs: "auto" (the map's device, or the CPU's cores where they are faster:
  // gpu/crf/dense_crf.h), "cpu" or "device".
  gpu::crf::CrfPath crf_path = gpu::crf::CrfPath::Auto;
  // Where label fusion runs, alike (gpu/compute_path.h; "cpu" needs map memory the host can
  // map: a CPU implementation of Vulkan or an integrated GPU).
  gpu::ComputePath fusion_path = gpu::ComputePath::Auto;
  slam::PointFilter points;
  map::NormalOptions normals;
  std::string device;  // Vulkan device: index or part of its name
  // Ground-truth label images named as the input's frames, for the evaluation written with
  // the map (map_files.h); empty = INPUT/labels where that exists.
  std::filesystem::path ground_truth;

  // Every field, for JSON (core/json_fields.h): what report.json records and --options reads.
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("run", self.run);
    visit("model", self.model);
    visit("simulated", self.simulated);
    visit("classes", self.classes);
    visit("crf", self.crf, kCrfScheduleNames);
    visit("crf_every", self.crf_every);
    visit("periodic_crf_scope", self.periodic_crf_scope, kCrfScopeNames);
    visit("fusion_history", self.fusion_history);
    visit("motion_views", self.motion_views);
    visit("motion_waits_for_next", self.motion_waits_for_next);
    visit("motion", self.motion);
    visit("crf_options", self.crf_options);
    visit("crf_path", self.crf_path, gpu::crf::kCrfPathNames);
    visit("fusion_path", self.fusion_path, gpu::kComputePathNames);
    visit("points", self.points);
    visit("normals", self.normals);
    visit("device", self.device);
    visit("ground_truth", self.ground_truth);
  }

  nlohmann::json toJson() const;
  // Options saved by toJson (or any part of them: missing keys keep their defaults), checked
  // (slam::SlamOptions::validate, map::MotionCheckOptions::validate); throws
  // std::invalid_argument naming the key.
  static MappingOptions fromJson(const nlohmann::json& json);
  // The same from a file: the options themselves, or a report.json holding them under
  // "options"; throws std::runtime_error naming the file and the problem.
  static MappingOptions fromFile(const std::filesystem::path& file);
};

}  // namespace semap::pipeline

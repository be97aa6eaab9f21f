// The mapping session (docs/architecture.md §3): a source runs through the SLAM threads; every
// finalised keyframe goes to the segmentation thread (keyframes only, as in the paper); the
// semantic thread, which owns the GPU queue, adds the keyframe's points with their normals
// to the GPU semantic map and fuses the keyframe's class scores into every point it sees.
// A keyframe's points join the map one keyframe late: the keyframes before it and the next
// one show which of them moved (map/motion_check.h); those are dynamic, take only their own
// keyframe's scores and stay out of the CRF.
// When the source ends, the optimised keyframe poses place the map and the CRF regularises
// it (schedule `final`, the paper's; `periodic` also runs it every crf_every keyframes, over
// the region of the points added since the last run or over the whole map, so a viewer sees
// regularised labels while the map grows; `off` skips it). Pose-graph updates reach the
// publisher as they happen.
//
// Fusion uses the keyframes' tracking-chained poses: they are what the keyframes were
// aligned with, accurate between neighbours, and — unlike pose-graph updates, which arrive
// from another thread at moments that depend on timing — the same on every run, so a file
// source gives the same map every time.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/class_set.h"
#include "core/latency.h"
#include "gpu/crf/dense_crf.h"
#include "map/gpu_semantic_map.h"
#include "pipeline/mapping_options.h"
#include "semantics/segmenter.h"
#include "slam/slam_runner.h"

namespace semap::pipeline {

enum class LabelLayer { Fused, Crf };

// A keyframe's points as they enter the map, for the publisher.
struct KeyframeChunkData {
  int keyframe = -1;
  uint64_t first = 0;        // map index of its first point; its points are [first, first + size)
  Sim3 world_from_keyframe;  // the pose fusion placed it with
  PinholeCamera camera;      // rectified
  double timestamp = 0;      // its frame's (a live frame's capture time)
  std::span<const map::MapPoint> points;  // in the keyframe's own frame
  cv::Mat image;                          // CV_8UC3 BGR, the rectified keyframe image
  cv::Mat labels;                         // CV_8U, the CNN's argmax labels of that image
};

// The keyframe SLAM still refines, as it is now (SlamOptions::keyframe_snapshot_every): its
// points with its own CNN labels, not fused. Shown until the keyframe joins the map.
struct KeyframePreviewData {
  int keyframe = -1;
  Sim3 world_from_keyframe;               // tracking-chained
  PinholeCamera camera;                   // rectified
  double timestamp = 0;                   // its frame's (a live frame's capture time)
  std::span<const map::MapPoint> points;  // in the keyframe's own frame
  std::span<const uint8_t> labels;        // per point: the keyframe's CNN argmax
  std::span<const float> confidences;     // per point: that class's probability
};

// What a session tells the outside while it runs (the worker streams it to the server).
// Called from the semantic thread, in order, except frameTracked; the spans are valid during
// the call only.
class MapPublisher {
 public:
  virtual ~MapPublisher() = default;
  // A frame went through the tracker (SLAM's tracking thread, as it happens).
  virtual void frameTracked(const slam::FrameRecord& /*record*/) {}
  // A live frame was dropped before tracking (it came while the tracker was behind).
  virtual void frameDropped() {}
  // Before anything else: the classes the map's labels index.
  virtual void started(const ClassSet& /*classes*/) {}
  // Before the first frame: the camera the session maps with (given, self-calibrated, assumed).
  virtual void calibrated(const Calibration& /*calibration*/) {}
  // A keyframe's points joined the map and its scores were fused; labelsUpdated(Fused) follows.
  // A keyframe joins when the next one arrives (the motion check needs it) or at the end.
  virtual void keyframeAdded(const KeyframeChunkData& /*chunk*/) {}
  // The keyframe being refined, before its keyframeAdded (which replaces it): any number of
  // times, each newer than the last, never after it joined.
  virtual void keyframePreviewed(const KeyframePreviewData& /*preview*/) {}
  // Labels of the whole map in point order: after a keyframe's fusion, after each CRF run.
  virtual void labelsUpdated(LabelLayer /*layer*/, std::span<const uint32_t> /*labels*/,
                             std::span<const float> /*confidences*/) {}
  // The pose graph moved keyframes (their chunks move with them); at the end, every
  // keyframe's optimised pose.
  virtual void posesUpdated(const std::vector<slam::KeyframePose>& /*poses*/) {}
  // SLAM started a new map: every point published so far is gone.
  virtual void mapReset() {}
};

struct MappedPoint {
  Eigen::Vector3f position;  // world frame, optimised poses
  std::array<uint8_t, 3> rgb;
  uint8_t label, crf_label;  // the CRF label equals the fused one when the CRF is off
  float confidence, crf_confidence;
  int keyframe;
  // Seen moving: its position holds only when its keyframe saw it. It takes no other
  // keyframe's scores and stays out of the static map's CRF.
  bool dynamic = false;
};

// A keyframe's own CNN labels (argmax, the "single frame" of the evaluation).
struct KeyframeLabels {
  int keyframe = -1;
  int frame_index = -1;
  std::string name;  // the frame's stem in the input
  cv::Mat labels;    // CV_8U, rectified camera size
};

struct MappingResult {
  slam::SlamRun slam;
  ClassSet classes;
  std::string segmenter;  // describe()
  std::string model;      // SessionSegmenter::model
  std::vector<MappedPoint> points;
  std::vector<KeyframeLabels> keyframe_labels;
  int keyframes_segmented = 0, keyframes_failed = 0, map_resets = 0;
  // Per keyframe: the segmenter's time; fusion's (normals, upload, kernels); and from SLAM
  // finalising the keyframe to its points and labels being in the map (queues included).
  LatencySamples segmentation, fusion, keyframe_to_map;
  bool fusion_on_cpu = false;  // fusion took the C++ path (gpu/ops/fusion_cpu.h)
  LatencySamples crf_latency;  // per CRF run, wall
  double median_depth = 0;     // of the points in their keyframes: the CRF's scale
  bool crf_ran = false;
  int crf_runs = 0;                      // periodic runs and the final one
  std::vector<uint64_t> crf_run_points;  // points each run covered, context included
  gpu::crf::DenseCrfReport crf;          // the last run's
  std::vector<std::string> warnings;
};

// The segmenter a session runs on its keyframes, and the class set of its map. `model` is
// what a later run needs to make the same one ("simulated", or the model's name or absolute
// manifest path); report.json records it. The caller chooses (app/session_segmenter.h).
struct SessionSegmenter {
  std::unique_ptr<semantics::Segmenter> segmenter;
  ClassSet classes;
  std::string model;
};

// Throws std::runtime_error / std::invalid_argument with the reason for bad inputs.
// `progress(frames_read, frames_total or -1)` after each frame. `source` (not owned) replaces
// the input options.run names (a live camera; see slam::runSlam).
MappingResult runMapping(const MappingOptions& options, SessionSegmenter segmenter,
                         MapPublisher* publisher = nullptr,
                         const std::function<void(int, int)>& progress = {},
                         slam::FrameSource* source = nullptr);

}  // namespace semap::pipeline

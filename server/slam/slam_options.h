// Every knob of the SLAM system in one place, with the units and the reason for each default.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "slam/depth_map.h"
#include "slam/map_optimiser.h"
#include "slam/se3_tracker.h"
#include "slam/two_view_initialiser.h"

namespace semap::slam {

struct SlamOptions {
  TrackerOptions tracker;
  DepthFilterOptions depth;
  InitialiserOptions initialiser;
  MapOptimiserOptions optimiser;

  // "features" (two-view ORB seed, semap's default) or "random" (LSD-SLAM's bootstrap).
  std::string initialisation = "features";
  // Frames the two-view initialiser may hold before it gives up on its reference.
  int max_initialisation_frames = 150;
  // Tracking quality (share of good residuals): at least `ok_quality` is ok (and refines
  // depth), at least `weak_quality` is weak (pose kept, no depth update), below is lost.
  float ok_quality = 0.6f;
  float weak_quality = 0.35f;
  // New keyframe when (distance / keyframe_distance)^2 + ((1 - usage) / keyframe_usage)^2
  // exceeds 1; distance = translation from the keyframe x its mean inverse depth (a share of
  // the scene depth), usage = share of its points still in view.
  float keyframe_distance = 0.15f;
  float keyframe_usage = 0.5f;
  // A map lost again within this many frames of initialisation, with at most
  // `collapse_keyframes` keyframes, has collapsed: start again from scratch.
  int collapse_frames = 60;
  int collapse_keyframes = 2;
  // Keyframes tried when relocalising after loss, most recent first, from the last pose.
  int relocalisation_candidates = 8;
  // Where those fail (the camera came back elsewhere): ORB + PnP against at most this many
  // keyframes spread over the whole map (0 = off), the placements with the most inliers
  // (up to `relocalisation_feature_tries`) verified by direct tracking; on the first lost
  // frame and every `relocalisation_feature_interval`-th after it. Measured on this machine
  // with 30 keyframes: 0.16 s per search (ORB matching mostly), so a long loss (a covered
  // lens) runs at a third of that cost.
  int relocalisation_feature_keyframes = 30;
  int relocalisation_feature_tries = 2;
  int relocalisation_feature_interval = 3;
  // Bounded queues of frames between the threads. For file sources they block (nothing is
  // dropped). A live source's frames wait for the tracker at most `live_queue` deep: when the
  // tracker is behind, the oldest is dropped, so the pose it reports is of a recent frame.
  // Live, the tracker also takes the newest depth map there is instead of waiting for the one
  // a frame behind, and a tracked frame that finds `live_queue` frames waiting for the depth
  // filter is not used to refine depth (keyframes always go; their own queue to the keyframe
  // graph is deeper, slam_system.cpp). One frame ahead keeps every thread busy: `semap bench
  // slam` on the 640 x 480 handheld rooms of seeds 1 and 3 peaks at 221-229 MB against
  // 228-237 with 2 (and 2 against 8: `semap slam` 325-329 MB against 368-388), in the same
  // time and with the same output.
  int queue_capacity = 1;
  bool live = false;
  int live_queue = 2;
  // The keyframe being refined, shown as it grows (SlamListener::keyframeSnapshot): when it
  // starts and after every `keyframe_snapshot_every` frames that refined its depth; 0 = never.
  // A live session shows it so that a keyframe is in the map long before it is final.
  int keyframe_snapshot_every = 0;
  uint32_t seed = 1;  // random initialisation

  void validate() const;  // throws std::invalid_argument naming the field
  nlohmann::json toJson() const;
  // Options saved by toJson (missing keys keep their defaults), validated; throws
  // std::invalid_argument naming the key.
  static SlamOptions fromJson(const nlohmann::json& json);
  // The same from a file: the options themselves, or a `semap slam` report.json holding them
  // under "options"; throws std::runtime_error naming the file and the problem.
  static SlamOptions fromFile(const std::filesystem::path& file);

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("tracker", self.tracker);
    visit("depth", self.depth);
    visit("initialiser", self.initialiser);
    visit("optimiser", self.optimiser);
    visit("initialisation", self.initialisation);
    visit("max_initialisation_frames", self.max_initialisation_frames);
    visit("ok_quality", self.ok_quality);
    visit("weak_quality", self.weak_quality);
    visit("keyframe_distance", self.keyframe_distance);
    visit("keyframe_usage", self.keyframe_usage);
    visit("collapse_frames", self.collapse_frames);
    visit("collapse_keyframes", self.collapse_keyframes);
    visit("relocalisation_candidates", self.relocalisation_candidates);
    visit("relocalisation_feature_keyframes", self.relocalisation_feature_keyframes);
    visit("relocalisation_feature_tries", self.relocalisation_feature_tries);
    visit("relocalisation_feature_interval", self.relocalisation_feature_interval);
    visit("queue_capacity", self.queue_capacity);
    visit("live", self.live);
    visit("live_queue", self.live_queue);
    visit("keyframe_snapshot_every", self.keyframe_snapshot_every);
    visit("seed", self.seed);
  }
};

}  // namespace semap::slam

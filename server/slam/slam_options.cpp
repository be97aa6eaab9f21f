#include "slam/slam_options.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/json_fields.h"

namespace semap::slam {

void SlamOptions::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("slam options: " + what); };
  if (initialisation != "features" && initialisation != "random")
    fail("initialisation must be 'features' or 'random'");
  if (tracker.coarsest_level < 0 || tracker.coarsest_level >= kPyramidLevels)
    fail("tracker.coarsest_level must satisfy 0 <= level < " + std::to_string(kPyramidLevels));
  if (tracker.finest_width < 1) fail("tracker.finest_width must be at least 1");
  if (!(tracker.min_correlation <= 1)) fail("tracker.min_correlation must be at most 1");
  if (!(tracker.brightness_prior >= 0) || !std::isfinite(tracker.brightness_prior))
    fail("tracker.brightness_prior must be a number >= 0");
  if (!(weak_quality > 0) || !(ok_quality >= weak_quality) || ok_quality > 1)
    fail("qualities must satisfy 0 < weak_quality <= ok_quality <= 1");
  if (!(keyframe_distance > 0) || !(keyframe_usage > 0))
    fail("keyframe_distance and keyframe_usage must be positive");
  if (queue_capacity < 1) fail("queue_capacity must be at least 1");
  if (live_queue < 1) fail("live_queue must be at least 1");
  if (keyframe_snapshot_every < 0) fail("keyframe_snapshot_every must not be negative");
  if (relocalisation_candidates < 0 || relocalisation_feature_keyframes < 0 ||
      relocalisation_feature_tries < 0)
    fail("relocalisation counts must not be negative");
  if (relocalisation_feature_interval < 1)
    fail("relocalisation_feature_interval must be at least 1");
  if (max_initialisation_frames < 2) fail("max_initialisation_frames must be at least 2");
  const WindowBundleOptions& bundle = optimiser.bundle;
  if (optimiser.bundle_window < 0) fail("optimiser.bundle_window must not be negative");
  if (bundle.level < 0 || bundle.coarsest_level < bundle.level ||
      bundle.coarsest_level >= kPyramidLevels)
    fail("optimiser.bundle levels must satisfy 0 <= level <= coarsest_level < " +
         std::to_string(kPyramidLevels));
  if (bundle.points_per_keyframe < 1 || bundle.cell < 1 || bundle.iterations < 1 ||
      !(bundle.max_variance > 0) || !(bundle.huber > 0))
    fail("optimiser.bundle sizes, variance and huber must be positive");
  if (depth.stereo.max_search_length_px < 1 || depth.stereo.max_search_length_px > 250)
    fail("depth.stereo.max_search_length_px must be in [1, 250]");
}

nlohmann::json SlamOptions::toJson() const { return json_fields::toJson(*this); }

SlamOptions SlamOptions::fromJson(const nlohmann::json& json) {
  return json_fields::validatedFromJson<SlamOptions>(json);
}

SlamOptions SlamOptions::fromFile(const std::filesystem::path& file) {
  return json_fields::fromOptionsOrReportFile(file, fromJson);
}

}  // namespace semap::slam

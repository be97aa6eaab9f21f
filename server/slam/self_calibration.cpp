#include "slam/self_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>

#include "core/parallel.h"

namespace semap::slam {
namespace {

constexpr double kDegrees = 180.0 / std::numbers::pi;

// d(fov)/d(fx) for fov = 2 atan(w / 2 fx), in degrees per pixel.
double fovPerPixel(const PinholeCamera& c) {
  const double half_width = 0.5 * c.width;
  return 2 * half_width / (c.fx * c.fx + half_width * half_width) * kDegrees;
}

std::string formatted(const char* format, double a, double b) {
  char text[64];
  std::snprintf(text, sizeof text, format, a, b);
  return text;
}

}  // namespace

std::string SelfCalibration::summary() const {
  std::string s = formatted("%.1f +- %.1f degrees", fov_deg, fov_std_deg) +
                  formatted(" (fx %.1f +- %.1f px)", camera.fx, focal_std);
  if (camera.distortion[0] != 0 || k1_std > 0)
    s += formatted(", k1 %.3f +- %.3f", camera.distortion[0], k1_std);
  if (camera.distortion[1] != 0) s += formatted(", k2 %.3f +- %.3f", camera.distortion[1], k2_std);
  return s;
}

nlohmann::json SelfCalibration::toJson() const {
  nlohmann::json j = {{"estimated", estimated}, {"camera", camera.toJson()},
                      {"fov_deg", fov_deg},     {"fov_std_deg", fov_std_deg},
                      {"fx_std", focal_std},    {"k1_std", k1_std},
                      {"k2_std", k2_std},       {"rms_px", rms_px},
                      {"frames", frames},       {"views", views},
                      {"points", points},       {"observations", observations},
                      {"seconds", seconds}};
  if (!estimated) j["reason"] = reason;
  return j;
}

namespace {

// The tracks of the first (`which` 0) or the second half of the views, renumbered.
ViewTracks halfOf(const ViewTracks& tracks, int which) {
  const int views = static_cast<int>(tracks.view_frames.size()), middle = views / 2;
  const int first = which == 0 ? 0 : middle, end = which == 0 ? middle : views;
  ViewTracks half;
  half.size = tracks.size;
  half.frames_read = tracks.frames_read;
  half.view_frames.assign(tracks.view_frames.begin() + first, tracks.view_frames.begin() + end);
  for (const auto& track : tracks.tracks) {
    std::vector<std::pair<int, Eigen::Vector2d>> kept;
    for (const auto& [view, pixel] : track)
      if (view >= first && view < end) kept.push_back({view - first, pixel});
    if (kept.size() >= 2) half.tracks.push_back(std::move(kept));
  }
  return half;
}

// How far apart the focal lengths of the clip's two halves, calibrated from `camera` apart, are
// (0 where either half gives no bundle).
double halvesDisagree(const ViewTracks& tracks, const PinholeCamera& camera,
                      const SelfCalibrationOptions& options) {
  std::vector<std::optional<LensBundleResult>> halves(2);
  parallelFor(
      2,
      [&](size_t begin, size_t end) {
        for (size_t h = begin; h < end; ++h) {
          const ViewTracks half = halfOf(tracks, static_cast<int>(h));
          ViewReconstruction reconstruction = reconstructViews(half, camera);
          if (reconstruction.registered() >= options.min_views)
            halves[h] = adjustLens(half, reconstruction, camera, options.bundle);
        }
      },
      options.threads);
  for (const auto& l : halves)
    if (!l || l->points < options.min_points || !(l->rms_px <= options.max_rms_px)) return 0;
  return std::abs(halves[0]->camera.fx - halves[1]->camera.fx);
}

// The search for the lens that explains the tracks best (see the header); its uncertainty
// widened by the spread of the nearly-as-good starts. nullopt, with `failure` saying why,
// where no start gave a bundle.
std::optional<LensBundleResult> searchLens(const ViewTracks& tracks, const PinholeCamera& guess,
                                           const SelfCalibrationOptions& options,
                                           std::string* failure) {
  const auto bundleFrom = [&](const PinholeCamera& start_camera, const LensBundleOptions& bundle,
                              std::string* why) -> std::optional<LensBundleResult> {
    ViewReconstruction reconstruction = reconstructViews(tracks, start_camera);
    if (reconstruction.registered() < options.min_views) {
      *why = reconstruction.failure.empty()
                 ? std::to_string(reconstruction.registered()) + " views could be placed"
                 : reconstruction.failure;
      return std::nullopt;
    }
    LensBundleResult lens = adjustLens(tracks, reconstruction, start_camera, bundle);
    // A start that diverged (points behind the cameras, the focal length at a bound) explains
    // nothing, whatever its cost.
    if (lens.points < options.min_points || !(lens.rms_px <= options.max_rms_px)) {
      *why = "the bundle adjustment did not converge (" + std::to_string(lens.points) +
             " points, reprojection " + formatted("%.1f px", lens.rms_px, 0) + ")";
      return std::nullopt;
    }
    return lens;
  };
  // The reconstruction holds the bundle near the focal length it was made at (the cost has a
  // minimum near each start): quick bundles from starts across the range, then closer round
  // the best, and a full one from the best. Starts are independent: they run on all cores,
  // each into its own slot, so the result does not depend on the scheduling.
  LensBundleOptions quick = options.bundle;
  quick.final_pass = false;
  quick.iterations = options.search_iterations;
  std::vector<LensBundleResult> tried;
  const auto tryAll = [&](const std::vector<PinholeCamera>& starts) {
    std::vector<std::optional<LensBundleResult>> results(starts.size());
    std::vector<std::string> why(starts.size());
    parallelFor(
        starts.size(),
        [&](size_t begin, size_t end) {
          for (size_t i = begin; i < end; ++i) results[i] = bundleFrom(starts[i], quick, &why[i]);
        },
        options.threads);
    for (size_t i = 0; i < starts.size(); ++i)
      if (results[i])
        tried.push_back(*results[i]);
      else
        *failure = why[i];
  };
  std::vector<PinholeCamera> starts;
  for (double fov : options.start_fov_deg)
    for (double k1 : options.start_k1) {
      starts.push_back(PinholeCamera::fromFieldOfView(guess.width, guess.height, fov));
      starts.back().distortion[0] = k1;
    }
  tryAll(starts);
  // The start that explains its tracks best (the least reprojection error over the
  // observations it explains: a quick bundle's cost also counts the bad tracks it has not
  // dropped yet), among those that placed most of the views (a wrong start places fewer, and
  // a few views are easily explained).
  int most_views = 0;
  for (const LensBundleResult& l : tried) most_views = std::max(most_views, l.views);
  const auto placesMost = [&](const LensBundleResult& l) { return 4 * l.views >= 3 * most_views; };
  const auto bestTried = [&]() {
    std::optional<LensBundleResult> best;
    for (const LensBundleResult& l : tried)
      if (placesMost(l) && (!best || l.rms_px < best->rms_px)) best = l;
    return best;
  };
  std::optional<LensBundleResult> best = bestTried();
  if (!best) return std::nullopt;
  for (double step : options.refine_steps) {
    starts.clear();
    for (double sign : {-1.0, 1.0}) {
      starts.push_back(best->camera);
      starts.back().fx = starts.back().fy = best->camera.fx * (1 + sign * step);
    }
    tryAll(starts);
    best = bestTried();
  }
  // The cost is flat along the focal length near its minimum, flatter than the covariance
  // says (tracks drift together from frame to frame): the focal lengths that explain the
  // tracks nearly as well bound the uncertainty too.
  double spread = 0;
  for (const LensBundleResult& l : tried)
    if (placesMost(l) && l.rms_px <= best->rms_px * (1 + options.near_best_error))
      spread = std::max(spread, std::abs(l.camera.fx - best->camera.fx));
  std::optional<LensBundleResult> final_bundle = bundleFrom(best->camera, options.bundle, failure);
  if (!final_bundle) return final_bundle;
  // And the two halves of the clip apart: where they disagree, the tracks pin the lens less
  // well than their count says (their errors are not independent).
  final_bundle->focal_std = std::max(
      {final_bundle->focal_std, 0.5 * spread, 0.5 * halvesDisagree(tracks, best->camera, options)});
  return final_bundle;
}

}  // namespace

SelfCalibration selfCalibrateFromTracks(const ViewTracks& tracks, const PinholeCamera& guess,
                                        const SelfCalibrationOptions& options) {
  SelfCalibration out;
  out.camera = guess;
  out.fov_deg = guess.horizontalFieldOfView();
  out.frames = tracks.frames_read;
  const auto fallBack = [&](std::string reason) {
    out.reason = std::move(reason);
    out.camera = guess;
    return out;
  };
  if (static_cast<int>(tracks.view_frames.size()) < options.min_views)
    return fallBack("too short or too still: " + std::to_string(tracks.view_frames.size()) +
                    " distinct views in " + std::to_string(tracks.frames_read) + " frames (needs " +
                    std::to_string(options.min_views) + ")");
  std::string failure;
  const std::optional<LensBundleResult> best = searchLens(tracks, guess, options, &failure);
  if (!best) return fallBack(failure);
  out.camera = best->camera;
  out.fov_deg = best->camera.horizontalFieldOfView();
  out.focal_std = best->focal_std;
  out.fov_std_deg = best->focal_std * fovPerPixel(best->camera);
  out.k1_std = best->k1_std;
  out.k2_std = best->k2_std;
  out.rms_px = best->rms_px;
  out.views = best->views;
  out.points = best->points;
  out.observations = best->observations;
  if (!(best->focal_std <= options.max_focal_std * best->camera.fx))
    return fallBack(
        "the focal length is poorly determined (" + out.summary() +
        "): the video's motion does not pin the lens down (it turned too little, or two lenses "
        "explain its tracks as well)");
  const double min_fx =
      PinholeCamera::fromFieldOfView(guess.width, guess.height, options.bundle.max_fov_deg).fx;
  const double max_fx =
      PinholeCamera::fromFieldOfView(guess.width, guess.height, options.bundle.min_fov_deg).fx;
  if (best->camera.fx <= min_fx * 1.001 || best->camera.fx >= max_fx * 0.999)
    return fallBack("the focal length ran to the limit of the search (" + out.summary() + ")");
  out.estimated = true;
  return out;
}

SelfCalibration selfCalibrate(FrameSource& source, const PinholeCamera& guess,
                              const SelfCalibrationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  SelfCalibration out =
      selfCalibrateFromTracks(collectViewTracks(source, options.tracks), guess, options);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace semap::slam

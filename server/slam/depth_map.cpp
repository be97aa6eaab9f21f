#include "slam/depth_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>
#include <new>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/lanes.h"
#include "core/parallel.h"

namespace semap::slam {
namespace {

// Regularisation looks at a 5x5 window (LSD-SLAM's): wide enough to bridge the one-pixel
// gaps of an edge, small enough to stay on one surface.
constexpr int kWindowRadius = 2;
// Stereo samples reach 2 pixels along the line and bilinear reads one more.
constexpr int kBorder = 3;

bool consistent(float d1, float var1, float d2, float var2, float factor) {
  const float diff = d1 - d2;
  return diff * diff <= factor * (var1 + var2);
}

}  // namespace

DepthMap::DepthMap(FramePtr keyframe, const DepthFilterOptions& options)
    : keyframe_(std::move(keyframe)), options_(options) {
  if (!keyframe_) throw std::invalid_argument("DepthMap: no keyframe");
  width_ = keyframe_->grey().cols;
  height_ = keyframe_->grey().rows;
  // Regularisation reads four windows side by side inside the border.
  if (width_ < 2 * kBorder + kLanes || height_ < 2 * kBorder + 1)
    throw std::invalid_argument("DepthMap: a " + std::to_string(width_) + " x " +
                                std::to_string(height_) + " keyframe is too small");
  cells_.assign(static_cast<size_t>(width_) * height_, DepthHypothesis{});
  const cv::Mat& gradient = keyframe_->pyramid.level(0).intensity_gradient;
  if (!gradient.empty()) max_gradient_ = maxGradient(gradient, options_.gradient_neighbourhood);
}

void DepthMap::requireGradients(const char* operation) const {
  if (max_gradient_.empty())
    throw std::logic_error(std::string("DepthMap::") + operation +
                           ": the keyframe has no finest-level gradients (a finalised one's map "
                           "can only be propagated)");
}

cv::Mat DepthMap::maxGradient(const cv::Mat& intensity_gradient, bool neighbourhood) {
  cv::Mat magnitude(intensity_gradient.size(), CV_32F);
  for (int y = 0; y < magnitude.rows; ++y) {
    const cv::Vec3f* g = intensity_gradient.ptr<cv::Vec3f>(y);
    float* m = magnitude.ptr<float>(y);
    for (int x = 0; x < magnitude.cols; ++x)
      m[x] = std::sqrt(g[x][1] * g[x][1] + g[x][2] * g[x][2]);
  }
  if (!neighbourhood) return magnitude;
  cv::Mat dilated;
  cv::dilate(magnitude, dilated, cv::Mat::ones(3, 3, CV_8U));
  return dilated;
}

bool DepthMap::hasGradient(int x, int y) const {
  return max_gradient_.at<float>(y, x) >= options_.min_gradient;
}

void DepthMap::initialiseRandom(uint32_t seed) {
  requireGradients("initialiseRandom");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> idepth(0.5f, 1.5f);
  const float variance = 0.5f * options_.max_variance;
  for (int y = kBorder; y < height_ - kBorder; ++y)
    for (int x = kBorder; x < width_ - kBorder; ++x) {
      if (!hasGradient(x, y)) continue;
      const float d = idepth(rng);
      cells_[index(x, y)] = {d, variance, d, variance, options_.validity_initial, 0, true};
    }
}

void DepthMap::initialiseFromIdepth(const cv::Mat& idepth, float variance) {
  requireGradients("initialiseFromIdepth");
  if (idepth.type() != CV_32F || idepth.cols != width_ || idepth.rows != height_)
    throw std::invalid_argument("DepthMap: inverse depth image of the wrong size or type");
  for (int y = kBorder; y < height_ - kBorder; ++y)
    for (int x = kBorder; x < width_ - kBorder; ++x) {
      const float d = idepth.at<float>(y, x);
      if (!(d > 0) || !hasGradient(x, y)) continue;
      cells_[index(x, y)] = {d, variance, d, variance, options_.validity_max, 0, true};
    }
}

void DepthMap::seed(int x, int y, float idepth, float variance) {
  if (x < kBorder || y < kBorder || x >= width_ - kBorder || y >= height_ - kBorder) return;
  cells_[index(x, y)] = {idepth, variance, idepth, variance, options_.validity_initial, 0, true};
}

void DepthMap::observePixel(const StereoPair& pair, int x, int y, float mean_idepth,
                            ObserveStats& stats) {
  DepthHypothesis& h = cells_[index(x, y)];
  const DepthFilterOptions& o = options_;
  StereoMatch match;
  if (!h.valid) {
    if (h.failures >= o.blacklist_after || !hasGradient(x, y)) return;
    const StereoResult result = searchEpipolar(
        pair, x, y, {0.0f, mean_idepth, o.max_idepth_relative * mean_idepth}, o.stereo, &match);
    if (result == StereoResult::kNoMatch) ++h.failures;
    if (result != StereoResult::kMatched || match.variance > o.max_variance) return;
    h = {match.idepth,       match.variance, match.idepth, match.variance,
         o.validity_initial, h.failures,     true};
    ++stats.created;
    return;
  }

  h.variance *= o.success_variance_growth;  // prediction: the world may have moved a little
  const float sd = std::sqrt(h.variance_smoothed);
  const float low = std::max(0.0f, h.idepth_smoothed - 2 * sd);
  const float high = h.idepth_smoothed + 2 * sd;
  const StereoResult result =
      searchEpipolar(pair, x, y, {low, h.idepth_smoothed, high}, o.stereo, &match);
  if (result == StereoResult::kBadGeometry || result == StereoResult::kOutOfImage) return;
  const bool matched = result == StereoResult::kMatched;
  if (!matched ||
      !consistent(match.idepth, match.variance, h.idepth, h.variance, o.consistency_factor)) {
    // No match, or one that contradicts the hypothesis: lose confidence; a hypothesis that
    // fails with no confidence left (new, hole-filled, or failed before) is dropped.
    ++(matched ? stats.inconsistent : stats.failed);
    h.variance *= o.failure_variance_growth;
    if (h.validity == 0 || h.variance > o.max_variance) h.valid = false;
    h.validity = static_cast<int16_t>(std::max(0, h.validity - o.validity_step_down));
    return;
  }
  // Kalman update of two Gaussians.
  const float total = h.variance + match.variance;
  h.idepth = (match.variance * h.idepth + h.variance * match.idepth) / total;
  h.variance = h.variance * match.variance / total;
  h.validity = static_cast<int16_t>(std::min<int>(o.validity_max, h.validity + o.validity_step_up));
  ++stats.updated;
}

ObserveStats DepthMap::observe(const Frame& frame, const SE3& frame_from_keyframe,
                               AffineBrightness brightness) {
  requireGradients("observe");
  const StereoPair pair(keyframe_->grey(), keyframe_->pyramid.level(0).intensity_gradient,
                        frame.grey(), keyframe_->camera(), frame_from_keyframe, brightness);
  const float mean_idepth = meanIdepth();
  ObserveStats total;
  std::mutex total_mutex;
  const auto rows = static_cast<size_t>(height_ - 2 * kBorder);
  parallelFor(
      rows,
      [&](size_t begin, size_t end) {
        ObserveStats stats;
        for (size_t r = begin; r < end; ++r) {
          const int y = static_cast<int>(r) + kBorder;
          for (int x = kBorder; x < width_ - kBorder; ++x)
            observePixel(pair, x, y, mean_idepth, stats);
        }
        std::lock_guard lock(total_mutex);
        total.created += stats.created;
        total.updated += stats.updated;
        total.inconsistent += stats.inconsistent;
        total.failed += stats.failed;
      },
      options_.threads);
  return total;
}

DepthMap::WindowPlanes DepthMap::windowPlanes() const {
  WindowPlanes planes;
  planes.cells = cells_.size();
  // Made for each pass and not kept: a map's neighbour in the pipeline (the next keyframe's,
  // the finalised one's) would otherwise hold its own. From malloc, not operator new: its
  // huge-page blocks (core/huge_page_new.cpp), made and freed every frame while other threads
  // allocate, raised the peak from 240 to 430 MB on half the runs of handheld seed 4.
  planes.values.reset(static_cast<float*>(std::malloc(3 * planes.cells * sizeof(float))));
  if (!planes.values) throw std::bad_alloc();
  float* idepth = planes.values.get();
  float* variance = idepth + planes.cells;
  float* validity = variance + planes.cells;
  for (size_t i = 0; i < planes.cells; ++i) {
    const DepthHypothesis& h = cells_[i];
    idepth[i] = h.idepth;
    variance[i] = h.variance;
    validity[i] = h.valid ? h.validity : -1.0f;
  }
  return planes;
}

bool DepthMap::needsWindow(int x, int y) const {
  // An empty cell is only ever filled, and only where the image has gradient: most cells of a
  // semi-dense map need no look at their window.
  const DepthHypothesis& centre = cells_[index(x, y)];
  return centre.valid || (centre.failures < options_.blacklist_after && hasGradient(x, y));
}

std::array<DepthMap::WindowSums, 4> DepthMap::sumFourWindows(const WindowPlanes& planes, int x,
                                                             int y) const {
  const DepthFilterOptions& o = options_;
  const float* idepth = planes.values.get();
  const float* variance = idepth + planes.cells;
  const float* validity = variance + planes.cells;
  const size_t c = index(x, y);
  const Lanes centre_idepth = loadLanes(idepth + c), centre_variance = loadLanes(variance + c);
  const LaneMask centre_valid = loadLanes(validity + c) >= 0.0f;
  const Lanes zero = {0, 0, 0, 0};
  Lanes validity_sum = zero, weight = zero, weighted_idepth = zero;
  for (int dy = -kWindowRadius; dy <= kWindowRadius; ++dy)
    for (int dx = -kWindowRadius; dx <= kWindowRadius; ++dx) {
      const size_t i = index(x + dx, y + dy);
      const Lanes n_idepth = loadLanes(idepth + i), n_variance = loadLanes(variance + i);
      const Lanes n_validity = loadLanes(validity + i);
      const LaneMask n_valid = n_validity >= 0.0f;
      validity_sum += n_valid ? n_validity : zero;
      const Lanes difference = n_idepth - centre_idepth;
      const LaneMask same_surface =
          difference * difference <= o.consistency_factor * (n_variance + centre_variance);
      const LaneMask counts = n_valid & (~centre_valid | same_surface);
      const Lanes w = 1.0f / (n_variance + o.smoothing_distance_variance *
                                               static_cast<float>(dx * dx + dy * dy));
      weight += counts ? w : zero;
      weighted_idepth += counts ? w * n_idepth : zero;
    }
  std::array<WindowSums, 4> out;
  for (int k = 0; k < kLanes; ++k) out[k] = {validity_sum[k], weight[k], weighted_idepth[k]};
  return out;
}

void DepthMap::finishWindow(int x, int y, const WindowSums& sums,
                            std::vector<std::pair<size_t, DepthHypothesis>>& changed) {
  const DepthFilterOptions& o = options_;
  const size_t i = index(x, y);
  const DepthHypothesis& centre = cells_[i];
  if (centre.valid && sums.validity < static_cast<float>(o.validity_sum_keep)) {
    DepthHypothesis outlier = centre;  // isolated
    outlier.valid = false;
    changed.emplace_back(i, outlier);
    return;
  }
  if (!centre.valid && sums.validity < static_cast<float>(o.validity_sum_fill)) return;
  const float d = sums.weighted_idepth / sums.weight;
  if (centre.valid) {
    cells_[i].idepth_smoothed = d;
    cells_[i].variance_smoothed = centre.variance;
  } else {
    const float variance = 0.5f * o.max_variance;
    changed.push_back({i, {d, variance, d, variance, 0, centre.failures, true}});
  }
}

void DepthMap::regularise() {
  requireGradients("regularise");
  const WindowPlanes planes = windowPlanes();
  // Every window reads the hypotheses as they were before the pass: the smoothed layer, which
  // no window reads, is written in place; the cells that appear or vanish change after it.
  std::vector<std::pair<size_t, DepthHypothesis>> changes;
  std::mutex changes_mutex;
  const auto rows = static_cast<size_t>(height_ - 2 * kBorder);
  parallelFor(
      rows,
      [&](size_t begin, size_t end) {
        std::vector<std::pair<size_t, DepthHypothesis>> changed;
        for (size_t r = begin; r < end; ++r) {
          const int y = static_cast<int>(r) + kBorder;
          for (int x = kBorder; x < width_ - kBorder; x += kLanes) {
            // The row's last four cells overlap the four before; those are done already.
            const int first = std::min(x, width_ - kBorder - kLanes);
            std::array<bool, kLanes> needed{};
            bool any = false;
            for (int k = 0; k < kLanes; ++k)
              any |= needed[k] = first + k >= x && needsWindow(first + k, y);
            if (!any) continue;
            const std::array<WindowSums, kLanes> sums = sumFourWindows(planes, first, y);
            for (int k = 0; k < kLanes; ++k)
              if (needed[k]) finishWindow(first + k, y, sums[k], changed);
          }
        }
        const std::lock_guard lock(changes_mutex);
        changes.insert(changes.end(), changed.begin(), changed.end());
      },
      options_.threads);
  for (const auto& [i, hypothesis] : changes) cells_[i] = hypothesis;
}

DepthMap DepthMap::propagate(FramePtr new_keyframe, const SE3& new_from_this) const {
  DepthMap next(std::move(new_keyframe), options_);
  const PinholeCamera& camera = keyframe_->camera();
  const Eigen::Matrix3d rotation = new_from_this.rotationMatrix();
  const Eigen::Vector3d& translation = new_from_this.translation();
  const cv::Mat& old_grey = keyframe_->grey();
  const cv::Mat& new_gradient = next.keyframe()->pyramid.level(0).intensity_gradient;
  // Sequential: the target pixel of one hypothesis depends on all others (occlusion).
  for (int y = kBorder; y < height_ - kBorder; ++y)
    for (int x = kBorder; x < width_ - kBorder; ++x) {
      const DepthHypothesis& h = cells_[index(x, y)];
      if (!h.valid) continue;
      const Eigen::Vector3d p =
          rotation * camera.unproject(x, y, 1.0 / h.idepth_smoothed) + translation;
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.project(p);
      const int u = static_cast<int>(std::lround(uv.x())),
                v = static_cast<int>(std::lround(uv.y()));
      if (u < kBorder || v < kBorder || u >= width_ - kBorder || v >= height_ - kBorder) continue;
      const float gradient = next.max_gradient_.at<float>(v, u);
      const float difference = new_gradient.at<cv::Vec3f>(v, u)[0] - old_grey.at<float>(y, x);
      if (difference * difference >
              options_.propagation_max_difference2 +
                  options_.propagation_gradient_factor * gradient * gradient ||
          gradient < options_.min_gradient)
        continue;
      const auto new_idepth = static_cast<float>(1.0 / p.z());
      const float ratio = new_idepth / h.idepth_smoothed;
      const float new_variance =
          h.variance * ratio * ratio * ratio * ratio * options_.propagation_variance_growth;
      DepthHypothesis& target = next.cells_[next.index(u, v)];
      if (target.valid) {
        if (!consistent(new_idepth, new_variance, target.idepth, target.variance,
                        options_.consistency_factor)) {
          if (new_idepth < target.idepth) continue;  // this one is occluded by the target
        } else {
          const float total = new_variance + target.variance;
          target.idepth = (target.variance * new_idepth + new_variance * target.idepth) / total;
          target.variance = target.variance * new_variance / total;
          target.validity = static_cast<int16_t>(
              std::min<int>(options_.validity_max, target.validity + h.validity));
          target.idepth_smoothed = target.idepth;
          target.variance_smoothed = target.variance;
          continue;
        }
      }
      target = {new_idepth, new_variance, new_idepth, new_variance, h.validity, 0, true};
    }
  next.regularise();
  return next;
}

void DepthMap::scale(float factor) {
  for (DepthHypothesis& h : cells_) {
    h.idepth *= factor;
    h.idepth_smoothed *= factor;
    h.variance *= factor * factor;
    h.variance_smoothed *= factor * factor;
  }
}

int DepthMap::validCount() const {
  return static_cast<int>(std::count_if(cells_.begin(), cells_.end(),
                                        [](const DepthHypothesis& h) { return h.valid; }));
}

float DepthMap::meanIdepth() const {
  double sum = 0;
  int count = 0;
  for (const DepthHypothesis& h : cells_)
    if (h.valid) {
      sum += h.idepth_smoothed;
      ++count;
    }
  return count > 0 ? static_cast<float>(sum / count) : 1.0f;
}

}  // namespace semap::slam

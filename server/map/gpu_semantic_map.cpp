#include "map/gpu_semantic_map.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <utility>

#include "core/parallel.h"
#include "gpu/ops/fusion_cpu.h"
#include "gpu/recorder.h"
#include "map/crf_region.h"

namespace semap::map {
namespace {

// Points per block are a multiple of this, so a block's dispatch has no partial workgroups
// but the last block's.
constexpr uint32_t kBlockGranularity = 1024;

void appendMatrix(std::vector<float>& table, const Sim3& pose) {
  const Eigen::Matrix4d m = pose.matrix();
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 4; ++col) table.push_back(static_cast<float>(m(row, col)));
}

}  // namespace

void SemanticMapOptions::validate() const {
  if (classes < 2 || classes > 64)
    throw std::invalid_argument("semantic map: classes must be in [2, 64]");
  if (!(score_eps > 0 && score_eps < 1))
    throw std::invalid_argument("semantic map: score_eps must be in (0, 1)");
  if (!(occlusion_sigmas > 0))
    throw std::invalid_argument("semantic map: occlusion_sigmas must be positive");
}

GpuSemanticMap::GpuSemanticMap(gpu::Context& context, SemanticMapOptions options)
    : context_(context), options_(options), fuse_(context), world_points_(context) {
  options_.validate();
  // The widest per-point array decides: M log-probabilities, or a vec4.
  const uint64_t widest = std::max<uint64_t>(16, uint64_t{options_.classes} * 4);
  uint64_t limit = context.info().max_storage_buffer_range;
  if (context.info().max_memory_allocation_size != 0)
    limit = std::min(limit, context.info().max_memory_allocation_size);
  uint64_t points = limit / widest;
  if (options_.block_points != 0) points = std::min<uint64_t>(points, options_.block_points);
  points = std::max<uint64_t>(kBlockGranularity, points - points % kBlockGranularity);
  block_points_ = static_cast<uint32_t>(std::min<uint64_t>(points, 1u << 30));
  log_table_ = gpu::uploadBuffer(context, gpu::logScoreTable(options_.score_eps), "map.log_table");
}

GpuSemanticMap::Block GpuSemanticMap::makeBlock() {
  const uint64_t n = block_points_;
  const std::string name = "map.block" + std::to_string(blocks_.size());
  auto buffer = [&](uint64_t bytes, const char* what) {
    return gpu::Buffer(context_, bytes, gpu::MemoryUsage::Device, name + "." + what);
  };
  return Block{buffer(n * 4, "keyframe"),
               buffer(n * 16, "position"),
               buffer(n * 16, "normal"),
               buffer(n * 4, "colour"),
               buffer(n * 4 * options_.classes, "log_probability"),
               buffer(n * 4, "label"),
               buffer(n * 4, "confidence"),
               buffer(n * 16, "world_position"),
               buffer(n * 16, "world_normal"),
               buffer(n * 4, "crf_label"),
               buffer(n * 4, "crf_confidence"),
               0};
}

uint64_t GpuSemanticMap::addPoints(std::span<const MapPoint> points) {
  const uint64_t first = size_;
  if (!points.empty()) crf_current_ = false;
  size_t done = 0;
  while (done < points.size()) {
    if (blocks_.empty() || blocks_.back().count == block_points_) blocks_.push_back(makeBlock());
    Block& b = blocks_.back();
    const size_t take = std::min<size_t>(points.size() - done, block_points_ - b.count);
    std::vector<uint32_t> keyframe(take), colour(take), label(take, 0);
    std::vector<float> position(4 * take), normal(4 * take),
        confidence(take, 1.0f / options_.classes);
    // Uniform probabilities: every log-probability equal, normalised to the largest = 0.
    const std::vector<float> logp(take * options_.classes, 0.0f);
    for (size_t i = 0; i < take; ++i) {
      const MapPoint& p = points[done + i];
      keyframe[i] = p.keyframe;
      colour[i] = p.rgb[0] | (p.rgb[1] << 8) | (p.rgb[2] << 16) | 0xff000000u;
      for (int k = 0; k < 3; ++k) {
        position[4 * i + k] = p.position[k];
        normal[4 * i + k] = p.normal[k];
      }
      position[4 * i + 3] = 1.0f;
    }
    for (size_t i = 0; i < take; ++i) dynamic_.push_back(points[done + i].dynamic);
    const uint64_t at = b.count;
    appendRuns(runs_, static_cast<uint32_t>(blocks_.size() - 1), static_cast<uint32_t>(at),
               points.subspan(done, take));
    b.keyframe.uploadSpan(std::span<const uint32_t>(keyframe), at * 4);
    b.colour.uploadSpan(std::span<const uint32_t>(colour), at * 4);
    b.label.uploadSpan(std::span<const uint32_t>(label), at * 4);
    b.position.uploadSpan(std::span<const float>(position), at * 16);
    b.normal.uploadSpan(std::span<const float>(normal), at * 16);
    b.confidence.uploadSpan(std::span<const float>(confidence), at * 4);
    b.log_probability.uploadSpan(std::span<const float>(logp), at * 4 * options_.classes);
    b.count += static_cast<uint32_t>(take);
    size_ += take;
    done += take;
  }
  return first;
}

void GpuSemanticMap::setKeyframePose(uint32_t keyframe, const Sim3& world_from_keyframe) {
  if (keyframe >= world_from_keyframe_.size()) {
    world_from_keyframe_.resize(keyframe + 1);
    has_pose_.resize(keyframe + 1, false);
  }
  world_from_keyframe_[keyframe] = world_from_keyframe;
  has_pose_[keyframe] = true;
}

std::vector<float> GpuSemanticMap::transformTable() const {
  std::vector<float> table;
  table.reserve(12 * world_from_keyframe_.size());
  for (size_t k = 0; k < world_from_keyframe_.size(); ++k) {
    if (has_pose_[k]) {
      appendMatrix(table, world_from_keyframe_[k]);
    } else {
      table.insert(table.end(), 12, 0.0f);  // no pose: shaders/world_points.comp gives w = 0
    }
  }
  return table;
}

GpuObservation GpuSemanticMap::upload(const KeyframeObservation& o) const {
  const PinholeCamera& c = o.camera;
  c.validate();
  if (o.scores.width != c.width || o.scores.height != c.height ||
      o.scores.classes != static_cast<int>(options_.classes))
    throw std::invalid_argument("fuse: scores do not match the camera size or the map's classes");
  const cv::Size size(c.width, c.height);
  if (o.inverse_depth.size() != size || o.inverse_depth.type() != CV_32F ||
      o.inverse_depth_sigma.size() != size || o.inverse_depth_sigma.type() != CV_32F)
    throw std::invalid_argument("fuse: inverse depth maps must be CV_32F of the camera size");
  const cv::Mat depth = o.inverse_depth.isContinuous() ? o.inverse_depth : o.inverse_depth.clone();
  const cv::Mat sigma =
      o.inverse_depth_sigma.isContinuous() ? o.inverse_depth_sigma : o.inverse_depth_sigma.clone();
  return {o.keyframe, c,
          gpu::uploadBuffer(context_, std::span<const float>(depth.ptr<float>(), depth.total()),
                            "fuse.idepth"),
          gpu::uploadBuffer(context_, std::span<const float>(sigma.ptr<float>(), sigma.total()),
                            "fuse.sigma"),
          gpu::uploadBuffer(context_, o.scores.data, "fuse.scores")};
}

FusionStats GpuSemanticMap::fuse(const GpuObservation& o, uint64_t first_point) {
  if (o.keyframe >= has_pose_.size() || !has_pose_[o.keyframe])
    throw std::invalid_argument("fuse: keyframe " + std::to_string(o.keyframe) + " has no pose");
  if (first_point >= size_) return {};
  crf_current_ = false;

  const PinholeCamera& c = o.camera;
  const float near = gpu::kFusionNear;
  const Sim3 observer_from_world = world_from_keyframe_[o.keyframe].inverse();
  // Composed in double once per keyframe; a keyframe without a pose sees no fusion.
  std::vector<std::optional<Eigen::Matrix<double, 3, 4>>> transform(world_from_keyframe_.size());
  auto transformOf = [&](uint32_t k) -> const Eigen::Matrix<double, 3, 4>* {
    if (k >= has_pose_.size() || !has_pose_[k]) return nullptr;
    if (!transform[k])
      transform[k] = (observer_from_world * world_from_keyframe_[k]).matrix().topRows<3>();
    return &*transform[k];
  };
  uint64_t tested = 0;
  const std::vector<std::vector<gpu::FusionRun>> runs = visibleRuns(
      runs_, blocks_.size(), block_points_, first_point, transformOf, c, near, o.keyframe, &tested);
  const gpu::FusionObservation view{&o.inverse_depth,
                                    &o.inverse_depth_sigma,
                                    &o.scores,
                                    &log_table_,
                                    static_cast<uint32_t>(c.width),
                                    static_cast<uint32_t>(c.height),
                                    options_.classes,
                                    static_cast<float>(c.fx),
                                    static_cast<float>(c.fy),
                                    static_cast<float>(c.cx),
                                    static_cast<float>(c.cy),
                                    near,
                                    options_.occlusion_sigmas};
  if (fusesOnCpu(view)) {
    for (size_t k = 0; k < blocks_.size(); ++k)
      gpu::fuseLabelsCpu(fusionPoints(blocks_[k]), view, runs[k]);
    return {tested, 0, true};
  }
  uint32_t most = 0;  // points tested in one block
  for (const std::vector<gpu::FusionRun>& list : runs) {
    uint32_t block = 0;
    for (const gpu::FusionRun& run : list) block += run.count;
    most = std::max(most, block);
  }
  if (!fusion_scratch_ || fusion_scratch_->points() < most)
    fusion_scratch_.emplace(
        context_,  // grown geometrically, but never past a block
        std::min(std::max(most, 2 * (fusion_scratch_ ? fusion_scratch_->points() : 0)),
                 block_points_));
  gpu::Recorder recorder(context_);
  recorder.timestamp("start");
  for (size_t k = 0; k < blocks_.size(); ++k) {
    const Block& b = blocks_[k];
    fuse_.record(recorder, fusionPoints(b), view, runs[k], *fusion_scratch_);
  }
  recorder.timestamp("fuse");
  recorder.submitAndWait();
  return {tested, recorder.totalMs()};
}

gpu::FusionPoints GpuSemanticMap::fusionPoints(const Block& b) {
  return {&b.position, &b.log_probability, &b.label, &b.confidence, b.count};
}

bool GpuSemanticMap::fusesOnCpu(const gpu::FusionObservation& view) const {
  if (!gpu::runsOnCpu(options_.fusion_path, &context_.info()) || blocks_.empty()) return false;
  // Every block's buffers are alike.
  const bool mapped = gpu::fusableOnCpu(fusionPoints(blocks_.front()), view);
  if (!mapped && options_.fusion_path == gpu::ComputePath::Cpu)
    throw std::invalid_argument(
        "fuse: fusion_path cpu needs map buffers the host can map (a CPU implementation of "
        "Vulkan or an integrated GPU); " +
        context_.info().name + " has none");
  return mapped;
}

void GpuSemanticMap::updateWorldPoints() {
  if (size_ == 0 || world_from_keyframe_.empty()) return;
  const gpu::Buffer transforms = gpu::uploadBuffer(context_, transformTable(), "world.transforms");
  gpu::Recorder recorder(context_);
  for (const Block& b : blocks_)
    world_points_.record(recorder, {&b.keyframe, &b.position, &b.normal, &transforms,
                                    static_cast<uint32_t>(world_from_keyframe_.size()),
                                    &b.world_position, &b.world_normal, b.count});
  recorder.submitAndWait();
}

void GpuSemanticMap::regularise(const gpu::crf::CrfOptions& options,
                                gpu::crf::DenseCrfReport* report, CrfScope scope,
                                gpu::crf::CrfPath path) {
  if (size_ == 0) return;
  updateWorldPoints();
  // Which points the CRF runs over, and which of them get its labels: the whole map where
  // some point has no CRF label yet from an earlier run or the kernels are not truncated.
  const double reach = options.radius_sigmas * std::max(options.theta_pn, options.theta_ps);
  const bool regional = scope == CrfScope::NewRegion && crf_covered_ > 0 && reach > 0;
  // The device path needs truncated kernels (its graphs are built there).
  const bool on_device = !gpu::crf::runsOnCpu(path, &context_.info()) && options.radius_sigmas > 0;
  if (on_device) {
    const CrfRegion candidates = wholeMapRegion();
    DeviceRegion region;
    if (regional) {
      std::vector<WorldBlock> world;
      for (size_t b = 0; b < blocks_.size(); ++b)
        world.push_back(
            {&blocks_[b].world_position, uint64_t{block_points_} * b, blocks_[b].count});
      if (!region_finder_) region_finder_ = std::make_unique<CrfRegionFinder>(context_);
      region = region_finder_->find(candidates.points, crf_covered_, reach, world);
    } else {
      region = CrfRegionFinder::upload(context_, candidates.points, candidates.replace);
    }
    gpu::crf::DenseCrfReport r;
    regulariseOnDevice(options, r, region, regional);
    if (report != nullptr) *report = r;
    last_crf_points_ = region.points;
  } else {
    std::vector<Eigen::Vector4f> world = worldPositions();
    // Dynamic points stay out, as points without a pose do: a moving car is no neighbour of
    // the road it was on.
    for (size_t i = 0; i < size_; ++i)
      if (dynamic_[i]) world[i].w() = 0.0f;
    const CrfRegion region =
        regional ? changedRegion(world, crf_covered_, reach) : wholeMapRegion();
    regulariseOnHost(options, report, world, region, regional, path);
    last_crf_points_ = region.points.size();
  }
  crf_current_ = true;
  crf_covered_ = size_;
}

CrfRegion GpuSemanticMap::wholeMapRegion() const {
  CrfRegion region;
  for (const PointRun& run : runs_) {
    if (run.dynamic || run.keyframe >= has_pose_.size() || !has_pose_[run.keyframe]) continue;
    const uint64_t first = uint64_t{run.block} * block_points_ + run.first;
    for (uint32_t k = 0; k < run.count; ++k)
      region.points.push_back(static_cast<uint32_t>(first + k));
  }
  region.replace.assign(region.points.size(), true);
  return region;
}

void GpuSemanticMap::regulariseOnHost(const gpu::crf::CrfOptions& options,
                                      gpu::crf::DenseCrfReport* report,
                                      const std::vector<Eigen::Vector4f>& world,
                                      const CrfRegion& region, bool regional,
                                      gpu::crf::CrfPath path) {
  const std::vector<Eigen::Vector4f> normals = worldNormals();
  const std::vector<float> logp = logProbabilities();
  // Labels of the points not replaced: the fused ones, but in a regional run the last run's
  // for the points it covered.
  std::vector<uint32_t> label = labels();
  std::vector<float> confidence = confidences();
  if (regional) {
    const std::vector<uint32_t> crf = gather<uint32_t>(&Block::crf_label, 1);
    const std::vector<float> crf_confidence = gather<float>(&Block::crf_confidence, 1);
    std::copy(crf.begin(), crf.begin() + crf_covered_, label.begin());
    std::copy(crf_confidence.begin(), crf_confidence.begin() + crf_covered_, confidence.begin());
  }
  // The CRF's input: the region's points, their fused probabilities (logp's largest is 0).
  const size_t m = options_.classes;
  gpu::crf::CrfInput in;
  in.classes = static_cast<int>(m);
  const size_t count = region.points.size();
  in.position = std::vector<Eigen::Vector3f>(count);
  in.normal = std::vector<Eigen::Vector3f>(count);
  in.probability = std::vector<float>(count * m);
  parallelFor(count, [&](size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) {
      const uint32_t i = region.points[k];
      in.position[k] = world[i].head<3>();
      in.normal[k] = normals[i].head<3>();
      double sum = 0;
      for (size_t c = 0; c < m; ++c) sum += std::exp(static_cast<double>(logp[i * m + c]));
      for (size_t c = 0; c < m; ++c)
        in.probability[k * m + c] = static_cast<float>(std::exp(double(logp[i * m + c])) / sum);
    }
  });
  std::vector<float> q;
  if (!in.position.empty())
    q = gpu::crf::runsOnCpu(path, &context_.info())
            ? gpu::crf::DenseCrf(options).run(std::move(in), report)
            : gpu::crf::DenseCrf(context_, static_cast<int>(m), options).run(std::move(in), report);
  for (size_t k = 0; k < region.points.size(); ++k) {
    if (!region.replace[k]) continue;
    const float* row = &q[k * m];
    const auto best = static_cast<uint32_t>(std::max_element(row, row + m) - row);
    label[region.points[k]] = best;
    confidence[region.points[k]] = row[best];
  }
  size_t at = 0;
  for (Block& b : blocks_) {
    b.crf_label.uploadSpan(std::span<const uint32_t>(label).subspan(at, b.count));
    b.crf_confidence.uploadSpan(std::span<const float>(confidence).subspan(at, b.count));
    at += b.count;
  }
}

template <typename T>
std::vector<T> GpuSemanticMap::gather(gpu::Buffer Block::*member, size_t per_point) const {
  std::vector<T> out(size_ * per_point);
  size_t at = 0;
  for (const Block& b : blocks_) {
    const size_t n = size_t{b.count} * per_point;
    (b.*member).download(std::as_writable_bytes(std::span<T>(out.data() + at, n)));
    at += n;
  }
  return out;
}

std::vector<float> GpuSemanticMap::logProbabilities() const {
  return gather<float>(&Block::log_probability, options_.classes);
}
std::vector<uint32_t> GpuSemanticMap::labels() const { return gather<uint32_t>(&Block::label, 1); }
std::vector<float> GpuSemanticMap::confidences() const {
  return gather<float>(&Block::confidence, 1);
}
std::vector<Eigen::Vector4f> GpuSemanticMap::worldPositions() const {
  return gather<Eigen::Vector4f>(&Block::world_position, 1);
}
std::vector<Eigen::Vector4f> GpuSemanticMap::worldNormals() const {
  return gather<Eigen::Vector4f>(&Block::world_normal, 1);
}

std::vector<uint32_t> GpuSemanticMap::crfLabels() const {
  return crf_current_ ? gather<uint32_t>(&Block::crf_label, 1) : labels();
}

std::vector<float> GpuSemanticMap::crfConfidences() const {
  return crf_current_ ? gather<float>(&Block::crf_confidence, 1) : confidences();
}

}  // namespace semap::map

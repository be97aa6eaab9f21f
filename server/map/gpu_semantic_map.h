// The semantic map's GPU-resident state (docs/architecture.md §6, §8): points anchored to
// keyframes, in blocks of structure-of-arrays buffers, and a keyframe pose table.
//
// Each point stores its keyframe, its position and normal in that keyframe's frame, a colour,
// and M log-probabilities (normalised so the largest is 0) with the fused label and
// confidence, and the CRF's label and confidence. Blocks hold at most blockPoints() points, chosen
// so that no buffer of a block exceeds one storage binding (128 MiB on lavapipe): kernels run once
// per block, and the map grows block by block without moving what is there. A pose-graph update
// rewrites only the pose table; updateWorldPoints() then recomputes world positions and normals on
// the GPU.
//
// Not thread-safe: owned by the semantic thread, which owns the GPU queue.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <span>
#include <vector>

#include "core/camera.h"
#include "core/score_map.h"
#include "core/transform.h"
#include "gpu/buffer.h"
#include "gpu/compute_path.h"
#include "gpu/context.h"
#include "gpu/crf/dense_crf.h"
#include "gpu/ops/fusion.h"
#include "gpu/ops/world_points.h"
#include "gpu/pipeline.h"
#include "map/crf_region.h"
#include "map/crf_region_device.h"
#include "map/fusion_runs.h"

namespace semap::map {

struct MapPoint {
  uint32_t keyframe = 0;
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // in the keyframe's frame
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();    // unit, keyframe frame; 0 = unknown
  std::array<uint8_t, 3> rgb{};
  // Seen moving (map/motion_check.h): only its own keyframe's scores are fused into it, and
  // the CRF leaves it out (it keeps its fused label).
  bool dynamic = false;
};

// What fusing one keyframe's segmentation needs (docs/architecture.md §6).
struct KeyframeObservation {
  uint32_t keyframe = 0;  // its entry in the pose table
  PinholeCamera camera;
  cv::Mat inverse_depth;        // CV_32F, camera size; <= 0 where unknown
  cv::Mat inverse_depth_sigma;  // CV_32F, std. dev. of the inverse depth
  ScoreMap scores;              // camera size, the map's class count
};

// A keyframe observation on the GPU: uploaded once, fused as often as needed.
struct GpuObservation {
  uint32_t keyframe = 0;
  PinholeCamera camera;
  gpu::Buffer inverse_depth, inverse_depth_sigma, scores;
};

struct FusionStats {
  uint64_t tested_points = 0;  // in the runs that the view may see (map/fusion_runs.h)
  double device_ms = 0;        // GPU time (0 on devices without timestamps, or on the CPU)
  bool on_cpu = false;         // fused by the C++ path (gpu/ops/fusion_cpu.h)
};

struct SemanticMapOptions {  // not JSON: the session makes it
  uint32_t classes = 13;
  float score_eps = 1e-3f;  // floor of a class probability: one confident wrong CNN
                            // output must not veto a class forever (log(0))
  float occlusion_sigmas = gpu::kOcclusionSigmas;  // occlusion test tolerance

  uint32_t block_points = 0;  // points per block; 0 = the largest the device allows
  // Where fusion runs (gpu/compute_path.h): Auto takes the C++ path on a CPU implementation
  // of Vulkan, in place in the map's buffers; Cpu needs buffers the host can map.
  gpu::ComputePath fusion_path = gpu::ComputePath::Auto;

  void validate() const;
};

class GpuSemanticMap {
 public:
  GpuSemanticMap(gpu::Context& context, SemanticMapOptions options);

  uint64_t size() const { return size_; }
  uint32_t classes() const { return options_.classes; }
  uint32_t blockPoints() const { return block_points_; }
  size_t blocks() const { return blocks_.size(); }

  // Appends points with uniform class probabilities; returns the index of the first.
  uint64_t addPoints(std::span<const MapPoint> points);
  // Sets (or moves) a keyframe's pose; the table grows to hold `keyframe`.
  void setKeyframePose(uint32_t keyframe, const Sim3& world_from_keyframe);
  // Checks an observation against the map and uploads it.
  GpuObservation upload(const KeyframeObservation& observation) const;
  // Fuses one keyframe's scores into every point from `first_point` on that it sees (one GPU
  // submission). The observing keyframe must have a pose; points of a keyframe without one,
  // and dynamic points of other keyframes, are left alone.
  FusionStats fuse(const GpuObservation& observation, uint64_t first_point = 0);
  FusionStats fuse(const KeyframeObservation& observation) { return fuse(upload(observation)); }
  // Where fusion runs from now on (SemanticMapOptions::fusion_path).
  void setFusionPath(gpu::ComputePath path) { options_.fusion_path = path; }
  // Recomputes world positions and normals of all points from the pose table.
  void updateWorldPoints();
  // The 3-D dense CRF (gpu/crf/dense_crf.h) from the fused probabilities, in world
  // coordinates (world points are updated first), over the whole map or over the region of
  // the points added since the last run (map/crf_region.h; the whole map on the first run):
  // sets the CRF label and confidence of every point it covers. `options` with bandwidths
  // resolved for the map's scale. Points of keyframes without a pose, and dynamic points,
  // keep their fused label. `path`: on the map's device or on the CPU's cores (Auto: the
  // faster for that device, gpu/crf/dense_crf.h). On the device the CRF reads the map's
  // buffers, finds a regional run's region there, and writes its labels there
  // (map/map_crf_device.cpp): nothing comes back but counts.
  enum class CrfScope { WholeMap, NewRegion };
  void regularise(const gpu::crf::CrfOptions& options, gpu::crf::DenseCrfReport* report = nullptr,
                  CrfScope scope = CrfScope::WholeMap,
                  gpu::crf::CrfPath path = gpu::crf::CrfPath::Auto);
  // Points the last regularise() ran over (context included).
  uint64_t lastCrfPoints() const { return last_crf_points_; }

  // Host copies, in point order (for exports, tests and the CRF's reference).
  std::vector<float> logProbabilities() const;  // classes per point
  std::vector<uint32_t> labels() const;
  std::vector<float> confidences() const;
  // The CRF's labels and confidences from the last regularise(); the fused ones where it has
  // not run since points were added or fused.
  std::vector<uint32_t> crfLabels() const;
  std::vector<float> crfConfidences() const;
  std::vector<Eigen::Vector4f> worldPositions() const;  // after updateWorldPoints(); w = 0: no pose
  std::vector<Eigen::Vector4f> worldNormals() const;

 private:
  struct Block {
    gpu::Buffer keyframe, position, normal, colour, log_probability, label, confidence,
        world_position, world_normal, crf_label, crf_confidence;
    uint32_t count = 0;
  };
  Block makeBlock();
  static gpu::FusionPoints fusionPoints(const Block& b);
  // Whether fuse() takes the C++ path for `view` (options_.fusion_path, mappable buffers).
  bool fusesOnCpu(const gpu::FusionObservation& view) const;
  // regularise() on the map's device, and on the host (the reference), over `region`.
  void regulariseOnDevice(const gpu::crf::CrfOptions& options, gpu::crf::DenseCrfReport& report,
                          const DeviceRegion& region, bool regional);
  // Every point of a posed keyframe that is not dynamic, all replaced (from the runs: nothing
  // read from the device).
  CrfRegion wholeMapRegion() const;
  void regulariseOnHost(const gpu::crf::CrfOptions& options, gpu::crf::DenseCrfReport* report,
                        const std::vector<Eigen::Vector4f>& world, const CrfRegion& region,
                        bool regional, gpu::crf::CrfPath path);
  std::vector<float> transformTable() const;  // world_from_keyframe, 12 floats; 0: no pose
  template <typename T>
  std::vector<T> gather(gpu::Buffer Block::*member, size_t per_point) const;

  gpu::Context& context_;
  SemanticMapOptions options_;
  uint32_t block_points_ = 0;
  std::vector<Block> blocks_;
  std::vector<PointRun> runs_;  // every point's, in point order
  uint64_t size_ = 0;
  bool crf_current_ = false;  // the CRF buffers hold regularise()'s result for every point
  uint64_t crf_covered_ = 0;  // points [0, crf_covered_) have CRF labels from some run
  uint64_t last_crf_points_ = 0;
  std::vector<bool> dynamic_;  // per point
  std::vector<Sim3> world_from_keyframe_;
  std::vector<bool> has_pose_;
  gpu::Buffer log_table_;
  gpu::FuseLabelsOp fuse_;
  std::optional<gpu::FusionScratch> fusion_scratch_;  // grown as fusion tests more points
  gpu::WorldPointsOp world_points_;
  std::unique_ptr<gpu::Pipeline> crf_gather_, crf_scatter_;  // shaders/crf_map.comp, on first use
  std::unique_ptr<CrfRegionFinder> region_finder_;           // on a regional run's first use
};

}  // namespace semap::map

// The mapping session end to end on a rendered sequence written to disk, as `semap map`
// runs it: SLAM, the simulated CNN on keyframes, fusion, the CRF, and the paper's Table 1
// evaluation, on a room (nyu13) and a street (camvid11). As the issue asks: fused labels at
// least 10 points above the single frame's pixel average, the CRF at least as good as fusion
// and better on class average; the same input must give the same map.
#include "pipeline/mapping_session.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <set>

#include "core/paths.h"
#include "pipeline/map_evaluation.h"
#include "pipeline/map_files.h"
#include "support/sanitizers.h"
#include "support/sequence_cache.h"
#include "support/simulated_segmenter.h"
#include "support/temp_dir.h"
#include "synth/sequence_writer.h"

namespace semap::pipeline {
namespace {

using test::kSanitized;

class MappingSessionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("mapping");
    writeSequence("indoor", "handheld", kSanitized ? 60 : 150);
  }
  // Sanitizers slow the renderer and SLAM some thirty-fold: a shorter, plainer sequence
  // checks the plumbing there; the full one checks the numbers.
  static void writeSequence(const std::string& scene, const std::string& trajectory, int frames,
                            bool traffic = false) {
    synth::SequenceOptions o;
    o.scene = scene;
    o.traffic = traffic;
    o.trajectory = trajectory;
    o.frames = frames;
    o.camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
    o.write_video = false;
    if (kSanitized) o.render.supersampling = 1;
    sequences_[traffic ? scene + "+traffic" : scene] = test::cachedSequence(o);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  // A session on a synthetic sequence, handed the simulated CNN as `semap map` would be.
  static MappingResult runSession(const MappingOptions& o, MapPublisher* publisher = nullptr,
                                  const std::function<void(int, int)>& progress = {}) {
    return runMapping(o, test::simulatedSegmenter(o.run.input), publisher, progress);
  }
  static MappingOptions options(const std::string& scene = "indoor") {
    MappingOptions o;
    o.run.input = sequences_.at(scene);
    return o;
  }
  // The paper's Table 1 for a mapped scene, printed.
  static MapEvaluation evaluate(const MappingResult& r, const std::string& scene = "indoor") {
    const std::filesystem::path& sequence = sequences_.at(scene);
    const MapEvaluation e = evaluateSavedMap(savedMapOf(r, sequence), sequence / "labels",
                                             *test::simulatedSegmenter(sequence).segmenter);
    std::cout << e.table(r.classes);
    EXPECT_EQ(e.keyframes, r.keyframes_segmented);
    EXPECT_GT(e.frames, e.keyframes);  // every labelled frame with a pose, not only keyframes
    EXPECT_GT(e.pixels, 1000u);
    EXPECT_TRUE(e.ceiling.has_value());  // every frame of a synthetic sequence is labelled
    return e;
  }
  static void expectTheIssuesGains(const MapEvaluation& e) {
    EXPECT_GE(e.fused.pixel_avg, e.single.pixel_avg + 0.10);
    EXPECT_GE(e.crf.pixel_avg, e.fused.pixel_avg);
    EXPECT_GT(e.crf.class_avg, e.fused.class_avg);
  }
  static test::TempDir* dir_;                                             // scratch
  static inline std::map<std::string, std::filesystem::path> sequences_;  // by scene
};
test::TempDir* MappingSessionTest::dir_ = nullptr;

TEST_F(MappingSessionTest, FusionAndTheCrfImproveTheLabels) {
  struct Counter : MapPublisher {
    int keyframes = 0, fusions = 0, crfs = 0;
    uint64_t points = 0;
    void keyframeAdded(const KeyframeChunkData& chunk) override {
      EXPECT_EQ(chunk.first, points);  // chunks arrive in map order
      EXPECT_FALSE(chunk.image.empty());
      EXPECT_EQ(chunk.image.size(), chunk.labels.size());
      points += chunk.points.size();
      ++keyframes;
    }
    void labelsUpdated(LabelLayer layer, std::span<const uint32_t> labels,
                       std::span<const float> confidences) override {
      EXPECT_EQ(labels.size(), points);  // the whole map, in point order
      EXPECT_EQ(confidences.size(), points);
      (layer == LabelLayer::Crf ? crfs : fusions) += 1;
    }
  } counter;
  const MappingResult r = runSession(options(), &counter);
  EXPECT_GE(r.keyframes_segmented, 2);
  EXPECT_EQ(r.keyframes_failed, 0);
  EXPECT_EQ(counter.keyframes, r.keyframes_segmented);
  EXPECT_EQ(counter.fusions, r.keyframes_segmented);
  EXPECT_EQ(counter.crfs, 1);
  EXPECT_TRUE(r.crf_ran);
  ASSERT_GT(r.points.size(), 1000u);
  EXPECT_LE(r.points.size(), counter.points);
  EXPECT_EQ(r.classes.name, "nyu13");
  for (const MappedPoint& p : r.points) {
    ASSERT_LT(p.label, r.classes.size());
    ASSERT_LT(p.crf_label, r.classes.size());
    ASSERT_TRUE(p.confidence > 0 && p.confidence <= 1.0f + 1e-6f);
  }
  const MapEvaluation e = evaluate(r);
  if (kSanitized) return;
  expectTheIssuesGains(e);
}

TEST_F(MappingSessionTest, FusionAndTheCrfImproveTheLabelsOnAStreet) {
  writeSequence("outdoor", "driving", kSanitized ? 30 : 150);
  const MappingResult r = runSession(options("outdoor"));
  EXPECT_EQ(r.classes.name, "camvid11");
  EXPECT_GE(r.keyframes_segmented, 2);
  const MapEvaluation e = evaluate(r, "outdoor");
  if (kSanitized) return;
  expectTheIssuesGains(e);
}

// Cars driving both ways, people walking, a cyclist: the gains hold, and the evaluation
// measures the dynamic flags against the sequence's motion masks.
TEST_F(MappingSessionTest, FusionAndTheCrfImproveTheLabelsOnAStreetWithTraffic) {
  writeSequence("outdoor", "driving", kSanitized ? 30 : 150, /*traffic=*/true);
  const MappingResult r = runSession(options("outdoor+traffic"));
  const MapEvaluation e = evaluate(r, "outdoor+traffic");
  ASSERT_TRUE(e.motion.has_value());
  EXPECT_EQ(e.motion->points, r.points.size());  // every point is made at a pixel of its frame
  EXPECT_GT(e.motion->moving, 0u);
  EXPECT_LE(e.motion->correct, std::min(e.motion->flagged, e.motion->moving));
  if (kSanitized) return;
  expectTheIssuesGains(e);
}

// The second run also shows the keyframes SLAM refines (as live sessions do), which must
// change nothing: each is previewed with its own labels before it joins the map, never after.
TEST_F(MappingSessionTest, TheSameInputGivesTheSameMap) {
  struct Previews : MapPublisher {
    std::set<int> added, previewed;
    int previews = 0, late = 0, malformed = 0;
    void keyframePreviewed(const KeyframePreviewData& p) override {
      ++previews;
      previewed.insert(p.keyframe);
      late += added.contains(p.keyframe);
      malformed += p.points.empty() || p.labels.size() != p.points.size() ||
                   p.confidences.size() != p.points.size();
    }
    void keyframeAdded(const KeyframeChunkData& c) override { added.insert(c.keyframe); }
  } previews;
  MappingOptions o = options();
  o.crf = CrfSchedule::Off;  // the CRF is covered above; fusion and geometry are the point here
  MappingOptions previewing = o;
  previewing.run.slam.keyframe_snapshot_every = 3;
  const MappingResult a = runSession(o), b = runSession(previewing, &previews);
  std::cout << previews.previews << " previews of " << previews.previewed.size() << " of "
            << previews.added.size() << " keyframes\n";
  EXPECT_GT(previews.previews, 0);
  EXPECT_EQ(previews.late, 0);
  EXPECT_EQ(previews.malformed, 0);
  for (const int k : previews.previewed) EXPECT_TRUE(previews.added.contains(k)) << k;
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t i = 0; i < a.points.size(); ++i) {
    ASSERT_EQ(a.points[i].position, b.points[i].position) << i;
    ASSERT_EQ(a.points[i].label, b.points[i].label) << i;
    ASSERT_EQ(a.points[i].crf_label, a.points[i].label) << i;  // the CRF was off
  }
}

// Periodic runs cover the region of the new points (map/crf_region.h), the final one the
// whole map; they do not change the final map, which is the final-only schedule's.
TEST_F(MappingSessionTest, PeriodicCrfRunsEveryFewKeyframesAndAtTheEnd) {
  // The CRF covers the map's static points (dynamic ones keep their fused labels).
  struct Counter : MapPublisher {
    int keyframes = 0, crfs = 0;
    size_t dynamic = 0;
    std::vector<size_t> map_size_at_crf;  // static points
    void keyframeAdded(const KeyframeChunkData& chunk) override {
      ++keyframes;
      for (const map::MapPoint& p : chunk.points) dynamic += p.dynamic;
    }
    void labelsUpdated(LabelLayer layer, std::span<const uint32_t> labels,
                       std::span<const float>) override {
      if (layer == LabelLayer::Crf) ++crfs, map_size_at_crf.push_back(labels.size() - dynamic);
    }
  } counter;
  MappingOptions o = options();
  o.crf = CrfSchedule::Periodic;
  o.crf_every = 2;
  const MappingResult r = runSession(o, &counter);
  EXPECT_EQ(r.crf_runs, counter.keyframes / 2 + 1);
  EXPECT_EQ(counter.crfs, r.crf_runs);
  ASSERT_EQ(r.crf_run_points.size(), static_cast<size_t>(r.crf_runs));
  EXPECT_EQ(r.crf_latency.count(), r.crf_run_points.size());
  EXPECT_EQ(r.crf_run_points.front(), counter.map_size_at_crf.front());  // the first: all
  const auto dynamic = static_cast<size_t>(std::count_if(
      r.points.begin(), r.points.end(), [](const MappedPoint& p) { return p.dynamic; }));
  EXPECT_LT(dynamic, r.points.size() / 100);  // a static room: few false detections
  EXPECT_EQ(r.crf_run_points.back(), r.points.size() - dynamic);  // the final: all
  size_t regional = 0;
  for (size_t k = 1; k + 1 < r.crf_run_points.size(); ++k) {
    EXPECT_LE(r.crf_run_points[k], counter.map_size_at_crf[k]);
    regional += r.crf_run_points[k] < counter.map_size_at_crf[k];
  }
  std::cout << "CRF runs over";
  for (size_t k = 0; k < r.crf_run_points.size(); ++k)
    std::cout << " " << r.crf_run_points[k] << "/" << counter.map_size_at_crf[k];
  std::cout << " points\n";
  if (!kSanitized) {  // the short sanitizer sequence has two runs, over the whole map
    EXPECT_GT(regional, 0u);
  }
  size_t changed = 0;
  for (const MappedPoint& p : r.points) changed += p.crf_label != p.label;
  EXPECT_GT(changed, 0u);  // the final run's labels, not the fused ones

  const MappingResult final_only = runSession(options());
  ASSERT_EQ(final_only.points.size(), r.points.size());
  for (size_t i = 0; i < r.points.size(); ++i)
    ASSERT_EQ(final_only.points[i].crf_label, r.points[i].crf_label) << i;
}

TEST_F(MappingSessionTest, StopsCleanlyWhenAsked) {
  // Asked from the reading loop's own progress, so the frame it stops at does not depend on
  // how far tracking has come (frames are read faster than they are tracked).
  constexpr int kStopAt = 30;  // after initialisation (frames 0 and 10), before the end
  std::atomic<bool> stop{false};
  MappingOptions o = options();
  o.run.stop = &stop;
  const MappingResult r = runSession(o, nullptr, [&](int read, int total) {
    ASSERT_GT(total, kStopAt);
    if (read == kStopAt) stop = true;
  });
  EXPECT_EQ(r.slam.frames_read, kStopAt);
  EXPECT_GT(r.points.size(), 0u);  // what was mapped before the stop is kept
  EXPECT_TRUE(r.crf_ran);
  ASSERT_FALSE(r.slam.warnings.empty());
  EXPECT_NE(r.slam.warnings[0].find("stopped after 30 frames"), std::string::npos);
}

TEST_F(MappingSessionTest, AKeyframeThatCannotBeSegmentedIsSkippedAndCounted) {
  // The simulated CNN reads each frame's labels: without them a keyframe cannot be segmented.
  const std::filesystem::path copy = dir_->path() / "holes";
  std::filesystem::copy(sequences_.at("indoor"), copy, std::filesystem::copy_options::recursive);
  for (int i = 15; i < 45; ++i)
    std::filesystem::remove(copy / "labels" / (indexedFrameName(i) + ".png"));
  MappingOptions o = options();
  o.run.input = copy;
  const MappingResult r = runSession(o);
  EXPECT_GT(r.keyframes_failed, 0);
  EXPECT_GT(r.keyframes_segmented, 0);
  EXPECT_GT(r.points.size(), 0u);
  bool warned = false;
  for (const std::string& w : r.warnings) warned |= w.find("not segmented") != std::string::npos;
  EXPECT_TRUE(warned);
  std::filesystem::remove_all(copy);
}

TEST_F(MappingSessionTest, BadInputsAreRefused) {
  MappingOptions o = options();
  o.run.input = dir_->path() / "missing";
  EXPECT_ANY_THROW(runMapping(o, test::simulatedSegmenter(options().run.input)));
  EXPECT_THROW(runMapping(options(), SessionSegmenter{}), std::invalid_argument);  // none given
}

}  // namespace
}  // namespace semap::pipeline

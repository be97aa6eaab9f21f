// Label fusion: the GPU kernel and its C++ reference agree bit for bit on log-probabilities
// and labels (confidences to float rounding), on random points and views and on a rendered
// scene; fusing several noisy views labels the scene better than one.
#include "gpu/ops/fusion.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "gpu/recorder.h"
#include "gpu/reference.h"
#include "support/gpu_fixture.h"
#include "synth/renderer.h"
#include "synth/simulated_cnn.h"
#include "synth/trajectory.h"

namespace semap::gpu {
namespace {

template <typename T>
std::vector<T> contents(const Buffer& b, size_t count) {
  std::vector<T> out(count);
  b.downloadSpan(std::span<T>(out));
  return out;
}

// Runs `views` one after another through the GPU op and the reference (into points from
// `first` on), and compares.
class FusionTest : public test::GpuTest {
 protected:
  void fuseBoth(reference::FusionState& state, const std::vector<reference::FusionView>& views,
                uint32_t first = 0) {
    const size_t n = state.keyframe.size();
    const uint32_t m = views.front().classes;
    Buffer position = uploadBuffer(context(), state.position, "pos");
    Buffer logp = uploadBuffer(context(), state.log_probability, "logp");
    Buffer label = uploadBuffer(context(), state.label, "label");
    Buffer confidence = uploadBuffer(context(), state.confidence, "conf");
    const FusionPoints points{&position, &logp, &label, &confidence, static_cast<uint32_t>(n)};
    FuseLabelsOp op(context(), variant_);
    const FusionScratch scratch(context(), static_cast<uint32_t>(n));
    for (const reference::FusionView& v : views) {
      Buffer depth = uploadBuffer(context(), v.inverse_depth, "depth");
      Buffer sigma = uploadBuffer(context(), v.inverse_depth_sigma, "sigma");
      Buffer scores = uploadBuffer(context(), v.scores, "scores");
      Buffer table = uploadBuffer(context(), v.log_table, "table");
      FusionObservation o{&depth, &sigma, &scores, &table, v.width, v.height,          v.classes,
                          v.fx,   v.fy,   v.cx,    v.cy,   v.near,  v.occlusion_sigmas};
      Recorder recorder(context());
      op.record(recorder, points, o, fusionRuns(state.keyframe, v.transforms, first), scratch);
      recorder.submitAndWait();
      observed_ += reference::fuseLabels(state, v, first);
    }
    const auto gpu_logp = contents<float>(logp, n * m);
    const auto gpu_label = contents<uint32_t>(label, n);
    const auto gpu_conf = contents<float>(confidence, n);
    EXPECT_EQ(std::memcmp(gpu_logp.data(), state.log_probability.data(), n * m * 4), 0)
        << "log-probabilities differ";
    size_t label_diff = 0;
    double conf_diff = 0;
    for (size_t i = 0; i < n; ++i) {
      label_diff += gpu_label[i] != state.label[i];
      conf_diff = std::max(conf_diff, double(std::abs(gpu_conf[i] - state.confidence[i])));
    }
    EXPECT_EQ(label_diff, 0u);
    EXPECT_LT(conf_diff, 1e-6);
  }
  size_t observed_ = 0;
  KernelVariant variant_ = KernelVariant::Auto;
};

// Random points (some of keyframes without a pose) seen by four random views.
void randomScene(uint32_t n, uint32_t m, reference::FusionState& state,
                 std::vector<reference::FusionView>& views) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-1.f, 1.f);
  const uint32_t w = 64, h = 48, keyframes = 5;
  for (uint32_t i = 0; i < n; ++i) {
    state.keyframe.push_back(i % (keyframes + 1));  // some points name a keyframe not in the table
    state.position.insert(state.position.end(), {unit(rng), unit(rng), 2.f + unit(rng), 1.f});
  }
  state.log_probability.assign(n * m, 0.f);
  state.label.assign(n, 0);
  state.confidence.assign(n, 1.f / m);
  for (int k = 0; k < 4; ++k) {
    reference::FusionView v;
    v.width = w, v.height = h, v.classes = m, v.fx = 40, v.fy = 40, v.cx = 31.5f, v.cy = 23.5f;
    for (uint32_t f = 0; f < keyframes; ++f) {
      const Eigen::Matrix3f r =
          Eigen::AngleAxisf(0.2f * unit(rng), Eigen::Vector3f(unit(rng), unit(rng), 1).normalized())
              .toRotationMatrix();
      const float s = 1.f + 0.1f * unit(rng);
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 3; ++col) v.transforms.push_back(s * r(row, col));
        v.transforms.push_back(0.3f * unit(rng));
      }
    }
    for (uint32_t p = 0; p < w * h; ++p) {
      // A third of the pixels have an inverse depth: some agree with the points, some not.
      v.inverse_depth.push_back(p % 3 == 0 ? 0.5f + 0.1f * unit(rng) : 0.f);
      v.inverse_depth_sigma.push_back(0.05f);
      for (uint32_t c = 0; c < m; ++c) v.scores.push_back(static_cast<uint8_t>(rng() % 256));
    }
    v.log_table = logScoreTable(1e-4f);
    views.push_back(std::move(v));
  }
}

TEST_F(FusionTest, RandomPointsAndViewsBitIdentical) {
  const uint32_t m = 14, n = 20'000;
  reference::FusionState state;
  std::vector<reference::FusionView> views;
  randomScene(n, m, state, views);
  fuseBoth(state, views);
  EXPECT_GT(observed_, n);  // most points are seen, over the four views
}

// Both ways of appending the observed points to the update's list (the device picks one).
TEST_F(FusionTest, BothAppendVariantsAreBitIdentical) {
  for (KernelVariant v : {KernelVariant::SharedMemory, KernelVariant::Subgroup}) {
    if (v == KernelVariant::Subgroup && !context().info().subgroup_ballot) continue;
    variant_ = v;
    observed_ = 0;
    reference::FusionState state;
    std::vector<reference::FusionView> views;
    randomScene(5'000, 5, state, views);
    fuseBoth(state, views);
    EXPECT_GT(observed_, 5'000u);
  }
}

// A keyframe's scores also go into the points of the keyframes after it: fusion from a
// first point on, leaving the points before it as they were.
TEST_F(FusionTest, FusionFromAFirstPointLeavesTheOthersAlone) {
  const uint32_t m = 14, n = 20'000, first = 12'345;
  reference::FusionState state;
  std::vector<reference::FusionView> views;
  randomScene(n, m, state, views);
  const reference::FusionState before = state;
  fuseBoth(state, views, first);
  EXPECT_GT(observed_, (n - first) / 2);
  EXPECT_TRUE(std::equal(state.log_probability.begin(), state.log_probability.begin() + first * m,
                         before.log_probability.begin()));
  size_t changed = 0;
  for (size_t i = first * m; i < n * m; ++i)
    changed += state.log_probability[i] != before.log_probability[i];
  EXPECT_GT(changed, 0u);
}

TEST_F(FusionTest, RenderedRoomFusionBeatsOneView) {
  // Points from frame 0's true depth; five noisy simulated-CNN views with true poses and
  // inverse depth. Accuracy of the fused labels against the points' true labels.
  const synth::Scene scene = synth::indoorRoom(4);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(160, 120, 62.7);
  const auto poses = synth::makeTrajectory(scene, "handheld", 60, 4);
  std::vector<synth::RenderedFrame> frames;
  std::vector<cv::Mat> labels;
  for (int i = 0; i < 60; i += 12) {
    frames.push_back(synth::render(scene, camera, poses[i], {.supersampling = 1}));
    labels.push_back(frames.back().label);
  }
  const synth::SimulatedCnn cnn(scene.classes, {.accuracy = 0.6}, labels);
  const uint32_t m = static_cast<uint32_t>(scene.classes.size());

  reference::FusionState state;
  std::vector<uint8_t> truth;
  for (int y = 0; y < camera.height; y += 2)
    for (int x = 0; x < camera.width; x += 2) {
      const Eigen::Vector3d p = camera.unproject(x, y, frames[0].depth.at<float>(y, x));
      state.keyframe.push_back(0);
      state.position.insert(state.position.end(), {float(p.x()), float(p.y()), float(p.z()), 1.f});
      truth.push_back(frames[0].label.at<uint8_t>(y, x));
    }
  const size_t n = truth.size();
  state.log_probability.assign(n * m, 0.f);
  state.label.assign(n, 0);
  state.confidence.assign(n, 1.f / m);

  std::vector<reference::FusionView> views;
  for (size_t k = 0; k < frames.size(); ++k) {
    reference::FusionView v;
    v.width = camera.width, v.height = camera.height, v.classes = m;
    v.fx = float(camera.fx), v.fy = float(camera.fy), v.cx = float(camera.cx),
    v.cy = float(camera.cy);
    const SE3 view_from_kf0 = poses[12 * k].inverse() * poses[0];
    const Eigen::Matrix4d t = view_from_kf0.matrix();
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 4; ++col) v.transforms.push_back(float(t(row, col)));
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x) {
        const float z = frames[k].depth.at<float>(y, x);
        v.inverse_depth.push_back(z > 0 ? 1.f / z : 0.f);
        v.inverse_depth_sigma.push_back(z > 0 ? 0.02f / z : 0.f);  // 2 % of the inverse depth
      }
    const ScoreMap scores = cnn.predict(frames[k].label, static_cast<int>(k));
    v.scores = scores.data;
    v.log_table = logScoreTable(1e-3f);
    views.push_back(std::move(v));
  }
  // Single view: fuse only the first.
  reference::FusionState single = state;
  reference::fuseLabels(single, views[0]);
  fuseBoth(state, views);
  size_t single_right = 0, fused_right = 0;
  for (size_t i = 0; i < n; ++i) {
    single_right += single.label[i] == truth[i];
    fused_right += state.label[i] == truth[i];
  }
  const double single_acc = double(single_right) / n, fused_acc = double(fused_right) / n;
  std::cout << "single view " << single_acc << ", five views fused " << fused_acc << "\n";
  EXPECT_GT(fused_acc, single_acc + 0.1);
}

}  // namespace
}  // namespace semap::gpu

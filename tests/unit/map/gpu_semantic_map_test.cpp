// The GPU semantic map: points in several blocks fuse exactly as the reference does, world
// positions follow the pose table, and normals fitted to depth match the rendered ones.
#include "map/gpu_semantic_map.h"

#include <gtest/gtest.h>

#include <cstring>
#include <iostream>
#include <random>

#include "gpu/reference.h"
#include "map/normals.h"
#include "support/gpu_fixture.h"
#include "synth/renderer.h"
#include "synth/simulated_cnn.h"
#include "synth/trajectory.h"

namespace semap::map {
namespace {

class SemanticMapTest : public test::GpuTest {};

Sim3 randomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  return Sim3(Eigen::Quaterniond(
                  Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d(u(rng), u(rng), 1).normalized())),
              Eigen::Vector3d(0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)), 1.0 + 0.2 * u(rng));
}

TEST_F(SemanticMapTest, BlocksFuseLikeTheReference) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  const uint32_t m = 13, keyframes = 4;
  GpuSemanticMap map(context(), {.classes = m, .block_points = 1024});
  EXPECT_EQ(map.blockPoints(), 1024u);
  std::vector<Sim3> poses;
  for (uint32_t k = 0; k < keyframes; ++k) {
    poses.push_back(randomPose(rng));
    map.setKeyframePose(k, poses.back());
  }
  std::vector<MapPoint> points;
  for (int i = 0; i < 5000; ++i)
    points.push_back({static_cast<uint32_t>(i % keyframes),
                      {u(rng), u(rng), 2.5f + u(rng)},
                      {0, 0, -1},
                      {1, 2, 3}});
  EXPECT_EQ(map.addPoints(std::span<const MapPoint>(points).first(1500)), 0u);
  EXPECT_EQ(map.addPoints(std::span<const MapPoint>(points).subspan(1500)), 1500u);
  EXPECT_EQ(map.size(), 5000u);
  EXPECT_EQ(map.blocks(), 5u);

  // The reference sees the same transform table the map builds: observer_from_keyframe.
  gpu::reference::FusionState state;
  for (const MapPoint& p : points) {
    state.keyframe.push_back(p.keyframe);
    state.position.insert(state.position.end(),
                          {p.position.x(), p.position.y(), p.position.z(), 1.f});
  }
  state.log_probability.assign(points.size() * m, 0.f);
  state.label.assign(points.size(), 0);
  state.confidence.assign(points.size(), 1.f / m);

  const PinholeCamera camera = PinholeCamera::fromFieldOfView(80, 60, 70.0);
  for (uint32_t observer = 0; observer < keyframes; ++observer) {
    KeyframeObservation o;
    o.keyframe = observer;
    o.camera = camera;
    o.inverse_depth = cv::Mat(60, 80, CV_32F, cv::Scalar(0));
    o.inverse_depth(cv::Rect(0, 0, 40, 60)).setTo(0.4f);  // half the image has depth
    o.inverse_depth_sigma = cv::Mat(60, 80, CV_32F, cv::Scalar(0.1f));
    o.scores = ScoreMap(80, 60, static_cast<int>(m));
    for (auto& s : o.scores.data) s = static_cast<uint8_t>(rng() % 256);
    map.fuse(o);

    gpu::reference::FusionView v;
    const Sim3 observer_from_world = poses[observer].inverse();
    for (uint32_t k = 0; k < keyframes; ++k) {
      const Eigen::Matrix4d t = (observer_from_world * poses[k]).matrix();
      for (int row = 0; row < 3; ++row)
        for (int col = 0; col < 4; ++col) v.transforms.push_back(static_cast<float>(t(row, col)));
    }
    v.inverse_depth.assign(o.inverse_depth.begin<float>(), o.inverse_depth.end<float>());
    v.inverse_depth_sigma.assign(o.inverse_depth_sigma.begin<float>(),
                                 o.inverse_depth_sigma.end<float>());
    v.scores = o.scores.data;
    v.log_table = gpu::logScoreTable(1e-3f);
    v.width = 80, v.height = 60, v.classes = m;
    v.fx = float(camera.fx), v.fy = float(camera.fy), v.cx = float(camera.cx),
    v.cy = float(camera.cy);
    gpu::reference::fuseLabels(state, v);
  }
  const std::vector<float> logp = map.logProbabilities();
  ASSERT_EQ(logp.size(), state.log_probability.size());
  EXPECT_EQ(std::memcmp(logp.data(), state.log_probability.data(), logp.size() * 4), 0);
  EXPECT_EQ(map.labels(), state.label);
}

// Five keyframes of a rendered room (160 x 120, 40 frames apart) with their simulated CNN
// scores (65 % right, errors spatially correlated) and true inverse depth, and the points of
// every other pixel with their normals in the keyframe's frame.
struct RenderedRoom {
  struct View {
    SE3 pose;  // world_from_keyframe
    KeyframeObservation observation;
    std::vector<MapPoint> points;
    std::vector<uint8_t> truth;    // per point
    std::vector<uint32_t> single;  // per point: its own keyframe's argmax
    std::vector<float> depth;      // per point
  };
  synth::Scene scene = synth::indoorRoom(4);
  uint32_t classes = static_cast<uint32_t>(scene.classes.size());
  std::vector<View> views;

  RenderedRoom() {
    const PinholeCamera camera = PinholeCamera::fromFieldOfView(160, 120, 62.7);
    const std::vector<SE3> poses = synth::makeTrajectory(scene, "handheld", 200, 4);
    std::vector<synth::RenderedFrame> frames;
    std::vector<cv::Mat> labels;
    for (int v = 0; v < 5; ++v) {
      frames.push_back(synth::render(scene, camera, poses[40 * v], {.supersampling = 1}));
      labels.push_back(frames.back().label);
    }
    const synth::SimulatedCnn cnn(scene.classes, {.accuracy = 0.65, .seed = 4}, labels);
    for (int v = 0; v < 5; ++v) {
      const auto kf = static_cast<uint32_t>(v);
      View view{poses[40 * v],
                {kf, camera, cv::Mat(120, 160, CV_32F, cv::Scalar(0)),
                 cv::Mat(120, 160, CV_32F, cv::Scalar(0)), cnn.predict(labels[v], v)},
                {},
                {},
                {},
                {}};
      KeyframeObservation& o = view.observation;
      const Eigen::Matrix3f camera_from_world =
          view.pose.rotation().toRotationMatrix().transpose().cast<float>();
      for (int y = 0; y < 120; ++y)
        for (int x = 0; x < 160; ++x) {
          const float z = frames[v].depth.at<float>(y, x);
          if (!(z > 0)) continue;
          o.inverse_depth.at<float>(y, x) = 1 / z;
          o.inverse_depth_sigma.at<float>(y, x) = 0.02f / z;
          if ((x + y) % 2 != 0) continue;
          const cv::Vec3f n = frames[v].normal.at<cv::Vec3f>(y, x);
          view.points.push_back({kf,
                                 camera.unproject(x, y, z).cast<float>(),
                                 camera_from_world * Eigen::Vector3f(n[0], n[1], n[2]),
                                 {0, 0, 0}});
          view.truth.push_back(labels[v].at<uint8_t>(y, x));
          const uint8_t* s = o.scores.pixel(x, y);
          view.single.push_back(static_cast<uint32_t>(std::max_element(s, s + classes) - s));
          view.depth.push_back(z);
        }
      views.push_back(std::move(view));
    }
  }
};

TEST_F(SemanticMapTest, FusionThenCrfRaiseTheLabelAccuracy) {
  // The paper's chain in small: five keyframes of the room add their points, then each
  // fuses its scores into every map point it sees; then the CRF over the whole map.
  const RenderedRoom room;
  const uint32_t m = room.classes;
  GpuSemanticMap map(context(), {.classes = m});
  std::vector<uint8_t> truth;
  std::vector<uint32_t> single;
  std::vector<float> depths;
  for (const RenderedRoom::View& view : room.views) {
    map.setKeyframePose(view.observation.keyframe, Sim3(view.pose));
    map.addPoints(view.points);
    truth.insert(truth.end(), view.truth.begin(), view.truth.end());
    single.insert(single.end(), view.single.begin(), view.single.end());
    depths.insert(depths.end(), view.depth.begin(), view.depth.end());
  }
  for (const RenderedRoom::View& view : room.views) map.fuse(view.observation);
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  gpu::crf::DenseCrfReport report;
  map.regularise(gpu::crf::CrfOptions{}.resolved(depths[depths.size() / 2]), &report);
  auto accuracy = [&](const std::vector<uint32_t>& l) {
    size_t right = 0;
    for (size_t i = 0; i < truth.size(); ++i) right += l[i] == truth[i];
    return double(right) / truth.size();
  };
  const double one = accuracy(single), fused = accuracy(map.labels()),
               crf = accuracy(map.crfLabels());
  std::cout << "single view " << one << ", fused " << fused << ", crf " << crf << " ("
            << truth.size() << " points, CRF " << report.total_ms << " ms)\n";
  EXPECT_GT(fused, one + 0.03);
  EXPECT_GT(crf, fused + 0.05);
  EXPECT_GT(crf, 0.9);
  const std::vector<float> confidence = map.crfConfidences();
  for (float c : confidence) ASSERT_TRUE(c > 1.0f / m - 1e-6f && c <= 1.0f + 1e-6f);
}

TEST_F(SemanticMapTest, FusionOnTheCpuEqualsTheDevicesBitForBit) {
  // Two maps of the room, one fused by the shader and one by the C++ path in place (the
  // buffers of lavapipe are the host's), each keyframe also into the points of the ones
  // before it, in several blocks: the same log-probabilities and labels, bit for bit.
  const RenderedRoom room;
  GpuSemanticMap on_device(
      context(),
      {.classes = room.classes, .block_points = 8192, .fusion_path = gpu::ComputePath::Device});
  GpuSemanticMap on_cpu(
      context(),
      {.classes = room.classes, .block_points = 8192, .fusion_path = gpu::ComputePath::Cpu});
  std::vector<GpuObservation> device_views, cpu_views;
  for (const RenderedRoom::View& view : room.views) {
    for (GpuSemanticMap* map : {&on_device, &on_cpu}) {
      map->setKeyframePose(view.observation.keyframe, Sim3(view.pose));
      map->addPoints(view.points);
    }
    device_views.push_back(on_device.upload(view.observation));
    cpu_views.push_back(on_cpu.upload(view.observation));
    for (size_t earlier = 0; earlier < device_views.size(); ++earlier) {
      const FusionStats device = on_device.fuse(device_views[earlier]);
      const FusionStats cpu = on_cpu.fuse(cpu_views[earlier]);
      EXPECT_FALSE(device.on_cpu);
      EXPECT_TRUE(cpu.on_cpu);
      EXPECT_EQ(cpu.tested_points, device.tested_points);
    }
  }
  ASSERT_GT(on_cpu.blocks(), 2u);
  EXPECT_EQ(on_cpu.logProbabilities(), on_device.logProbabilities());
  EXPECT_EQ(on_cpu.labels(), on_device.labels());
  const std::vector<float> a = on_cpu.confidences(), b = on_device.confidences();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i)
    ASSERT_NEAR(a[i], b[i], 1e-6f) << "point " << i;  // exp rounds its own way on each
  // The C++ path is what Auto takes on a CPU implementation of Vulkan.
  GpuSemanticMap automatic(context(), {.classes = room.classes});
  automatic.setKeyframePose(0, Sim3(room.views[0].pose));
  automatic.addPoints(room.views[0].points);
  EXPECT_EQ(automatic.fuse(room.views[0].observation).on_cpu, context().info().type == "cpu");
}

TEST_F(SemanticMapTest, TheCrfOnTheCpuLabelsTheMapAsTheDeviceDoes) {
  // On lavapipe Auto takes the CPU's cores. The device path runs on the map's own buffers
  // in map order, the CPU path on a host copy in spatial order. With every neighbour within
  // the radius kept, the graphs are the same up to the order of their rows, and so are the
  // labels; with 32 sampled neighbours each path samples its own (the samples follow the
  // order), and both label the map alike.
  const RenderedRoom room;
  // In one block, or in a dozen (each block's points are gathered and labelled by their own
  // dispatches).
  for (uint32_t block_points : {0u, 4096u}) {
    SCOPED_TRACE("block points " + std::to_string(block_points));
    GpuSemanticMap map(context(), {.classes = room.classes, .block_points = block_points});
    for (const RenderedRoom::View& view : room.views) {
      map.setKeyframePose(view.observation.keyframe, Sim3(view.pose));
      map.addPoints(view.points);
      map.fuse(view.observation);
    }
    if (block_points != 0) {
      ASSERT_GT(map.blocks(), 3u);
    }
    auto agreement = [](const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
      size_t same = 0;
      for (size_t i = 0; i < a.size(); ++i) same += a[i] == b[i];
      return static_cast<double>(same) / static_cast<double>(a.size());
    };
    gpu::crf::CrfOptions all = gpu::crf::CrfOptions{};
    all.max_neighbours = 0;
    all = all.resolved(1.0);
    gpu::crf::DenseCrfReport device_report, cpu_report, auto_report;
    map.regularise(all, &device_report, GpuSemanticMap::CrfScope::WholeMap,
                   gpu::crf::CrfPath::Device);
    const std::vector<uint32_t> on_device = map.crfLabels();
    const std::vector<float> device_confidence = map.crfConfidences();
    map.regularise(all, &cpu_report, GpuSemanticMap::CrfScope::WholeMap, gpu::crf::CrfPath::Cpu);
    EXPECT_FALSE(device_report.on_cpu);
    EXPECT_TRUE(cpu_report.on_cpu);
    EXPECT_EQ(cpu_report.edges[0], device_report.edges[0]);
    EXPECT_EQ(cpu_report.edges[1], device_report.edges[1]);
    EXPECT_GE(agreement(map.crfLabels(), on_device), 0.9995);
    const std::vector<float> cpu_confidence = map.crfConfidences();
    double largest = 0;
    for (size_t i = 0; i < cpu_confidence.size(); ++i)
      largest = std::max(largest, double(std::abs(cpu_confidence[i] - device_confidence[i])));
    EXPECT_LT(largest, 1e-3);
    if (block_points != 0) continue;

    const gpu::crf::CrfOptions sampled = gpu::crf::CrfOptions{}.resolved(2.0);
    map.regularise(sampled, &device_report, GpuSemanticMap::CrfScope::WholeMap,
                   gpu::crf::CrfPath::Device);
    const std::vector<uint32_t> sampled_on_device = map.crfLabels();
    map.regularise(sampled, &auto_report);
    EXPECT_EQ(auto_report.on_cpu, context().info().type == "cpu");
    EXPECT_GE(agreement(map.crfLabels(), sampled_on_device), 0.98);
    EXPECT_NEAR(double(device_report.edges[0]), double(auto_report.edges[0]),
                0.01 * double(auto_report.edges[0]));
  }
}

TEST_F(SemanticMapTest, ARegionalCrfRunCoversOnlyTheNewPointsRegion) {
  // Three keyframes of the room, fused and regularised; then the same room seen again by two
  // keyframes placed 100 m away. A regional run covers exactly the new points, leaves the
  // first labels as they were, and labels the new points as a whole-map run does.
  const RenderedRoom room;
  // Both paths: on the CPU's cores (lavapipe's Auto) and on the map's device.
  for (gpu::crf::CrfPath path : {gpu::crf::CrfPath::Auto, gpu::crf::CrfPath::Device}) {
    SCOPED_TRACE(path == gpu::crf::CrfPath::Auto ? "auto" : "device");
    GpuSemanticMap map(context(), {.classes = room.classes});
    const Sim3 far_away(Eigen::Quaterniond::Identity(), Eigen::Vector3d(100, 0, 0), 1.0);
    auto addKeyframe = [&](int v) {
      const RenderedRoom::View& view = room.views[static_cast<size_t>(v)];
      map.setKeyframePose(view.observation.keyframe,
                          v < 3 ? Sim3(view.pose) : far_away * Sim3(view.pose));
      const uint64_t first = map.addPoints(view.points);
      map.fuse(view.observation);
      return first;
    };
    for (int v = 0; v < 3; ++v) addKeyframe(v);
    const gpu::crf::CrfOptions options = gpu::crf::CrfOptions{}.resolved(2.0);
    map.regularise(options, nullptr, GpuSemanticMap::CrfScope::NewRegion, path);  // first run: all
    EXPECT_EQ(map.lastCrfPoints(), map.size());
    const std::vector<uint32_t> before = map.crfLabels();
    const uint64_t first_new = addKeyframe(3);
    addKeyframe(4);
    map.regularise(options, nullptr, GpuSemanticMap::CrfScope::NewRegion, path);
    EXPECT_EQ(map.lastCrfPoints(), map.size() - first_new);
    const std::vector<uint32_t> regional = map.crfLabels();
    EXPECT_TRUE(std::equal(before.begin(), before.end(), regional.begin()));
    map.regularise(options, nullptr, GpuSemanticMap::CrfScope::WholeMap, path);
    EXPECT_EQ(map.lastCrfPoints(), map.size());
    const std::vector<uint32_t> whole = map.crfLabels();
    // Not all: the K sampled neighbours of a point follow the candidates' order in the cell
    // grid, which shifts with the point set, so points near a decision boundary may flip
    // (measured: 98.1 % the same).
    size_t same = 0;
    for (size_t i = first_new; i < whole.size(); ++i) same += whole[i] == regional[i];
    EXPECT_GE(static_cast<double>(same), 0.97 * static_cast<double>(whole.size() - first_new));
  }
}

TEST_F(SemanticMapTest, WorldPointsFollowThePoseTable) {
  std::mt19937 rng(6);
  GpuSemanticMap map(context(), {.classes = 4, .block_points = 1024});
  std::vector<MapPoint> points;
  for (int i = 0; i < 3000; ++i)
    points.push_back({static_cast<uint32_t>(i % 4), {0.1f * i, 1.f, 2.f}, {0, 0, -1}, {}});
  map.addPoints(points);
  const Sim3 a = randomPose(rng), b = randomPose(rng), c = randomPose(rng);
  map.setKeyframePose(0, a);
  map.setKeyframePose(1, b);
  map.setKeyframePose(3, c);  // keyframe 2 has no pose: a gap in the table
  map.updateWorldPoints();
  auto check = [&](const Sim3& pose0) {
    const auto world = map.worldPositions();
    const auto normals = map.worldNormals();
    for (size_t i = 0; i < points.size(); ++i) {
      const uint32_t k = points[i].keyframe;
      if (k == 2) {
        EXPECT_EQ(world[i].w(), 0.f);
        continue;
      }
      const Sim3& pose = k == 0 ? pose0 : k == 1 ? b : c;
      const Eigen::Vector3d expected = pose * points[i].position.cast<double>();
      EXPECT_LT((world[i].head<3>().cast<double>() - expected).norm(), 1e-4 * (1 + expected.norm()))
          << i;
      const Eigen::Vector3d n = pose.rotation() * Eigen::Vector3d(0, 0, -1);
      EXPECT_LT((normals[i].head<3>().cast<double>() - n).norm(), 1e-5);
    }
  };
  check(a);
  // A pose-graph correction: only the table changes.
  const Sim3 moved = randomPose(rng);
  map.setKeyframePose(0, moved);
  map.updateWorldPoints();
  check(moved);
}

TEST_F(SemanticMapTest, RefusesMismatchedObservations) {
  GpuSemanticMap map(context(), {.classes = 4});
  map.addPoints(std::vector<MapPoint>(10));
  KeyframeObservation o;
  o.camera = PinholeCamera::fromFieldOfView(8, 6, 60);
  o.inverse_depth = cv::Mat(6, 8, CV_32F, cv::Scalar(0));
  o.inverse_depth_sigma = o.inverse_depth.clone();
  o.scores = ScoreMap(8, 6, 4);
  EXPECT_THROW(map.fuse(o), std::invalid_argument);  // keyframe 0 has no pose
  map.setKeyframePose(0, Sim3());
  o.scores = ScoreMap(8, 6, 5);
  EXPECT_THROW(map.fuse(o), std::invalid_argument);  // wrong class count
  o.scores = ScoreMap(8, 6, 4);
  EXPECT_NO_THROW(map.fuse(o));
  EXPECT_THROW(GpuSemanticMap(context(), {.classes = 1}), std::invalid_argument);
}

TEST(Normals, MatchTheRenderedSurfaces) {
  const synth::Scene scene = synth::indoorRoom(2);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  const SE3 pose = synth::makeTrajectory(scene, "handheld", 1, 2)[0];
  const synth::RenderedFrame f = synth::render(scene, camera, pose, {.supersampling = 1});
  cv::Mat inverse_depth(f.depth.size(), CV_32F);
  for (int y = 0; y < f.depth.rows; ++y)
    for (int x = 0; x < f.depth.cols; ++x) {
      const float z = f.depth.at<float>(y, x);
      inverse_depth.at<float>(y, x) = z > 0 ? 1.f / z : 0.f;
    }
  const cv::Mat normals = normalsFromInverseDepth(inverse_depth, camera);
  const Eigen::Matrix3d camera_from_world = pose.rotationMatrix().transpose();
  size_t compared = 0, close = 0;
  for (int y = 2; y < camera.height - 2; ++y)
    for (int x = 2; x < camera.width - 2; ++x) {
      const cv::Vec3f n = normals.at<cv::Vec3f>(y, x);
      if (cv::norm(n) == 0) continue;
      const cv::Vec3f t = f.normal.at<cv::Vec3f>(y, x);
      const Eigen::Vector3d truth = camera_from_world * Eigen::Vector3d(t[0], t[1], t[2]);
      const double cosine = truth.dot(Eigen::Vector3d(n[0], n[1], n[2]));
      ++compared;
      close += cosine > std::cos(10.0 * M_PI / 180.0);
    }
  EXPECT_GT(compared, static_cast<size_t>(camera.width * camera.height * 0.8));
  EXPECT_GT(double(close) / compared, 0.95);  // within 10 degrees, depth edges included
}

}  // namespace
}  // namespace semap::map

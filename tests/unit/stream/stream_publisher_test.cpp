// The stream a worker sends, replayed as a viewer would: decode every chunk, apply every
// label update in the chunk's decoded order; the labels shown must be the map's own labels
// for the same points (found by position), for the fused layer and the CRF's.
#include "stream/stream_publisher.h"

#include <gtest/gtest.h>

#include <cmath>
#include <unordered_map>

#include "map/draco_chunk.h"
#include "support/sanitizers.h"
#include "support/simulated_segmenter.h"
#include "support/temp_dir.h"
#include "synth/sequence_writer.h"

namespace semap::stream {
namespace {

using test::kSanitized;

// Records what the map itself said, then lets the real publisher encode it.
struct Witness : StreamPublisher {
  using StreamPublisher::StreamPublisher;
  struct Keyframe {
    uint64_t first = 0;
    std::vector<Eigen::Vector3f> positions;
    std::vector<bool> dynamic;
  };
  std::map<int, Keyframe> keyframes;
  std::vector<uint32_t> last_labels[2];
  void keyframeAdded(const pipeline::KeyframeChunkData& c) override {
    Keyframe& k = keyframes[c.keyframe];
    k.first = c.first;
    for (const map::MapPoint& p : c.points) {
      k.positions.push_back(p.position);
      k.dynamic.push_back(p.dynamic);
    }
    StreamPublisher::keyframeAdded(c);
  }
  void labelsUpdated(pipeline::LabelLayer layer, std::span<const uint32_t> labels,
                     std::span<const float> confidences) override {
    last_labels[layer == pipeline::LabelLayer::Crf].assign(labels.begin(), labels.end());
    StreamPublisher::labelsUpdated(layer, labels, confidences);
  }
};

// The input point nearest to `p` among `positions` (hashed by millimetre cells).
class NearestPoint {
 public:
  explicit NearestPoint(const std::vector<Eigen::Vector3f>& positions) : positions_(positions) {
    for (size_t i = 0; i < positions.size(); ++i) cells_[key(cell(positions[i]))].push_back(i);
  }
  int64_t find(const Eigen::Vector3f& p) const {
    const Eigen::Vector3i c = cell(p);
    int64_t best = -1;
    float best_distance = 1e9f;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (size_t i : it->second) {
            const float d = (positions_[i] - p).squaredNorm();
            if (d < best_distance) best = static_cast<int64_t>(i), best_distance = d;
          }
        }
    return best;
  }

 private:
  static Eigen::Vector3i cell(const Eigen::Vector3f& p) {
    return (p / 1e-3f).array().floor().cast<int>();
  }
  static int64_t key(const Eigen::Vector3i& c) {
    return (int64_t{c.x()} * 73856093) ^ (int64_t{c.y()} * 19349663) ^ (int64_t{c.z()} * 83492791);
  }
  const std::vector<Eigen::Vector3f>& positions_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

TEST(StreamPublisher, LabelUpdatesFollowTheDecodedPointOrder) {
  test::TempDir dir("stream");
  synth::SequenceOptions s;
  s.frames = kSanitized ? 50 : 100;
  s.camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  s.write_video = false;
  if (kSanitized) s.render.supersampling = 1;
  synth::writeSequence(s, dir.path() / "room");

  std::vector<proto::ServerMessage> messages;
  Witness witness([&](const proto::ServerMessage& m) { messages.push_back(m); },
                  {.preview_dir = dir.path() / "previews"});
  pipeline::MappingOptions o;
  o.run.input = dir.path() / "room";
  std::filesystem::create_directories(dir.path() / "previews");
  const pipeline::MappingResult result =
      pipeline::runMapping(o, test::simulatedSegmenter(o.run.input), &witness,
                           [&](int read, int total) { witness.progress(read, total); });
  witness.finalStatus(proto::SessionStatus::DONE, "", {});

  // Replay as a viewer.
  struct Shown {
    map::ChunkPoints points;
    std::string labels[2];
  };
  std::map<uint32_t, Shown> shown;
  int hellos = 0, previews = 0, statuses = 0, poses = 0;
  for (const proto::ServerMessage& m : messages) {
    if (m.has_hello()) {
      ++hellos;
      EXPECT_EQ(m.hello().class_set(), "nyu13");
      EXPECT_EQ(m.hello().classes_size(), 13);
      EXPECT_EQ(m.hello().camera().width(), 320u);
      EXPECT_EQ(hellos == 1 && shown.empty(), true);  // before any chunk
    }
    if (m.has_chunk()) {
      Shown& s2 = shown[m.chunk().keyframe_id()];
      s2.points = map::decodeChunk(m.chunk().draco());
      EXPECT_EQ(s2.points.size(), m.chunk().point_count());
      s2.labels[0].assign(s2.points.label.begin(), s2.points.label.end());
    }
    if (m.has_labels()) {
      ASSERT_TRUE(shown.contains(m.labels().keyframe_id())) << "labels before their chunk";
      Shown& s2 = shown[m.labels().keyframe_id()];
      ASSERT_EQ(m.labels().labels().size(), s2.points.size());
      ASSERT_EQ(m.labels().confidences().size(), s2.points.size());
      s2.labels[m.labels().layer() == proto::LabelUpdate::CRF] = m.labels().labels();
    }
    previews += m.has_preview();
    statuses += m.has_status();
    poses += m.has_poses();
  }
  EXPECT_EQ(hellos, 1);
  EXPECT_EQ(shown.size(), witness.keyframes.size());
  EXPECT_EQ(previews, static_cast<int>(witness.keyframes.size()));
  EXPECT_GE(statuses, 1);
  EXPECT_GE(poses, 1);  // at least the final optimised poses
  EXPECT_TRUE(std::filesystem::is_regular_file(dir.path() / "previews" / "0.jpg") ||
              !witness.keyframes.empty());

  size_t dynamic_sent = 0, dynamic_mapped = 0, dynamic_wrong = 0;
  for (const auto& [id, k] : witness.keyframes) {
    const Shown& s2 = shown.at(static_cast<uint32_t>(id));
    const NearestPoint nearest(k.positions);
    for (size_t d = 0; d < s2.points.size(); ++d) {
      dynamic_sent += s2.points.dynamic[d];
      dynamic_wrong += (s2.points.dynamic[d] != 0) !=
                       k.dynamic[static_cast<size_t>(nearest.find(s2.points.position[d]))];
    }
    dynamic_mapped += static_cast<size_t>(std::count(k.dynamic.begin(), k.dynamic.end(), true));
  }
  EXPECT_EQ(dynamic_sent, dynamic_mapped);  // every chunk carries its points' dynamic flags
  EXPECT_LE(dynamic_wrong, result.points.size() / 1000);  // only points that share a cell swap

  for (int layer = 0; layer < 2; ++layer) {
    size_t agree = 0, total = 0;
    for (const auto& [id, k] : witness.keyframes) {
      const Shown& s2 = shown.at(static_cast<uint32_t>(id));
      ASSERT_EQ(s2.labels[layer].size(), k.positions.size()) << "layer " << layer;
      const NearestPoint nearest(k.positions);
      for (size_t d = 0; d < s2.points.size(); ++d) {
        const int64_t i = nearest.find(s2.points.position[d]);
        ASSERT_GE(i, 0);
        agree += static_cast<uint8_t>(s2.labels[layer][d]) ==
                 witness.last_labels[layer][k.first + static_cast<uint64_t>(i)];
        ++total;
      }
    }
    ASSERT_GT(total, 1000u);
    // Points that share a quantisation cell may swap; anything else would be a wrong order.
    EXPECT_GE(static_cast<double>(agree) / total, 0.999) << "layer " << layer;
  }
  EXPECT_GE(result.points.size(), 1000u);
}

}  // namespace
}  // namespace semap::stream

namespace semap::stream {
namespace {

slam::FrameRecord record(int index, double t, slam::TrackingState state, int keyframe) {
  slam::FrameRecord r;
  r.index = index;
  r.timestamp = t;
  r.state = state;
  r.keyframe = keyframe;
  r.raw_world_from_frame = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(index, 0, 0));
  return r;
}

TEST(StreamPublisher, EveryFrameIsSentAsTrackedAndCountedOnceWithItsPose) {
  std::vector<proto::ServerMessage> messages;
  LiveClock clock;
  StreamPublisher publisher([&](const proto::ServerMessage& m) { messages.push_back(m); },
                            {.live_clock = &clock});
  using slam::TrackingState;
  const double now = LiveClock::now();
  clock.arrived(now - 1.0, now - 1.0);  // the client's clock is this one
  publisher.frameTracked(record(0, now - 1.0, TrackingState::kInitialising, -1));
  publisher.frameTracked(record(1, now - 0.9, TrackingState::kInitialising, -1));
  // Initialised: the initialiser's frames are tracked again, then the next ones.
  publisher.frameTracked(record(0, now - 1.0, TrackingState::kOk, 0));
  publisher.frameTracked(record(1, now - 0.9, TrackingState::kOk, 0));
  publisher.frameTracked(record(1, now - 0.9, TrackingState::kOk, 0));
  publisher.frameTracked(record(2, now - 0.8, TrackingState::kLost, -1));
  publisher.frameDropped();
  publisher.frameTracked(record(4, now - 0.6, TrackingState::kWeak, 0));

  ASSERT_EQ(messages.size(), 7u);
  const proto::TrackedFrame& first = messages[0].tracked();
  EXPECT_EQ(first.frame_index(), 0u);
  EXPECT_EQ(first.tracking(), "initialising");
  EXPECT_FALSE(first.has_pose());
  const proto::TrackedFrame& last = messages.back().tracked();
  EXPECT_EQ(last.frame_index(), 4u);
  EXPECT_DOUBLE_EQ(last.t_s(), now - 0.6);
  EXPECT_TRUE(last.has_pose());
  EXPECT_EQ(last.tracking(), "weak");
  EXPECT_DOUBLE_EQ(last.world_from_camera().tx(), 4.0);

  const proto::SessionStatus status =
      publisher.statusMessage(proto::SessionStatus::RUNNING, "", {}).status();
  EXPECT_EQ(status.frames_tracked(), 3u);  // frames 0, 1 and 4 have a pose
  EXPECT_EQ(status.frames_dropped(), 1u);
  EXPECT_EQ(status.tracking(), "weak");
  ASSERT_EQ(status.latencies_size(), 1u);  // no keyframe yet
  EXPECT_EQ(status.latencies(0).stage(), "pose");
  EXPECT_EQ(status.latencies(0).samples(), 3u);
  // Each was measured when its pose came, a second or less after its capture.
  EXPECT_GT(status.latencies(0).median_ms(), 500.0);
  EXPECT_LT(status.latencies(0).p95_ms(), 1500.0);
}

// A keyframe still refined goes out as provisional chunks with its own labels, each a new
// revision; its final chunk replaces them with the next revision, and the fused labels that
// follow name that revision. The keyframe's latency is its first appearance, "fused" its final.
TEST(StreamPublisher, AKeyframeBeingRefinedIsProvisionalUntilItsFinalRevision) {
  std::vector<proto::ServerMessage> messages;
  LiveClock clock;
  StreamPublisher publisher([&](const proto::ServerMessage& m) { messages.push_back(m); },
                            {.live_clock = &clock});
  publisher.started(*builtinClassSet("camvid11"));
  const double now = LiveClock::now();
  clock.arrived(now - 2.0, now - 2.0);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(64, 48, 60);
  std::vector<map::MapPoint> points;
  for (int i = 0; i < 20; ++i)
    points.push_back(
        {3, Eigen::Vector3f(0.1f * i, 0, 2), Eigen::Vector3f::Zero(), {9, 9, 9}, false});
  const std::vector<uint8_t> own(points.size(), 4);
  const std::vector<float> probability(points.size(), 0.5f);
  for (int snapshot = 0; snapshot < 2; ++snapshot)
    publisher.keyframePreviewed({3, Sim3(), camera, now - 1.0, points, own, probability});
  publisher.keyframeAdded({3, 0, Sim3(), camera, now - 1.0, points, {}, {}});
  const std::vector<uint32_t> fused(points.size(), 7);
  publisher.labelsUpdated(pipeline::LabelLayer::Fused, fused, probability);
  publisher.labelsUpdated(pipeline::LabelLayer::Crf, std::vector<uint32_t>(points.size(), 8),
                          probability);

  std::vector<proto::KeyframeChunk> chunks;
  std::vector<proto::LabelUpdate> labels;
  for (const proto::ServerMessage& m : messages) {
    if (m.has_chunk()) chunks.push_back(m.chunk());
    if (m.has_labels()) labels.push_back(m.labels());
  }
  EXPECT_TRUE(messages.front().has_hello());
  ASSERT_EQ(chunks.size(), 3u);
  for (size_t k = 0; k < chunks.size(); ++k) {
    EXPECT_EQ(chunks[k].keyframe_id(), 3u);
    EXPECT_EQ(chunks[k].revision(), k + 1);
    EXPECT_EQ(chunks[k].provisional(), k < 2);
    const map::ChunkPoints decoded = map::decodeChunk(chunks[k].draco());
    ASSERT_EQ(decoded.size(), points.size());
    for (size_t i = 0; i < decoded.size(); ++i)
      EXPECT_EQ(decoded.label[i], k < 2 ? 4 : 7);  // its own CNN's, then the fused ones
  }
  ASSERT_EQ(labels.size(), 1u);  // the CRF's; the final chunk carries the fused labels
  EXPECT_EQ(labels[0].revision(), 3u);

  const proto::SessionStatus status =
      publisher.statusMessage(proto::SessionStatus::RUNNING, "", {}).status();
  EXPECT_EQ(status.keyframes(), 1u);  // provisional chunks are not in the map's counts
  EXPECT_EQ(status.points(), points.size());
  std::map<std::string, proto::StageLatency> latency;
  for (const proto::StageLatency& l : status.latencies()) latency[l.stage()] = l;
  ASSERT_TRUE(latency.contains("keyframe") && latency.contains("fused"));
  EXPECT_EQ(latency["keyframe"].samples(), 1u);  // once per keyframe, at its first chunk
  EXPECT_EQ(latency["fused"].samples(), 1u);
  EXPECT_GT(latency["keyframe"].median_ms(), 900.0);
  EXPECT_GE(latency["fused"].median_ms(), latency["keyframe"].median_ms());
}

}  // namespace
}  // namespace semap::stream

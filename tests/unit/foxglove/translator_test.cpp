// The stream in Foxglove's schemas, message by message: a chunk becomes its keyframe's frame
// and a cloud with the chunk's decoded points (scaled by the keyframe's Sim3 scale), labels
// redraw the cloud, a new scale redraws it, stale labels are dropped, and a late subscriber's
// state holds each channel's latest message.
#include "foxglove/translator.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "foxglove/FrameTransforms.pb.h"
#include "foxglove/PointCloud.pb.h"
#include "foxglove/SceneUpdate.pb.h"

namespace semap::foxglove {
namespace {

map::ChunkPoints somePoints(size_t n, uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> coordinate(-1, 1);
  map::ChunkPoints p;
  for (size_t i = 0; i < n; ++i) {
    p.position.emplace_back(coordinate(random), coordinate(random), 2 + coordinate(random));
    p.rgb.push_back({static_cast<uint8_t>(i), 100, 200});
    p.label.push_back(static_cast<uint8_t>(i % 5));
    p.confidence.push_back(static_cast<uint8_t>(i % 256));
    p.dynamic.push_back(i % 7 == 0);
  }
  return p;
}

proto::Sim3 pose(double tx, double scale) {
  proto::Sim3 s;
  s.set_qw(std::sqrt(0.5));
  s.set_qz(std::sqrt(0.5));
  s.set_tx(tx);
  s.set_scale(scale);
  return s;
}

proto::ServerMessage chunkMessage(uint32_t id, uint32_t revision, const map::ChunkPoints& points,
                                  double scale) {
  proto::ServerMessage m;
  proto::KeyframeChunk& c = *m.mutable_chunk();
  c.set_keyframe_id(id);
  c.set_revision(revision);
  *c.mutable_world_from_keyframe() = pose(id, scale);
  c.set_draco(map::encodeChunk(points).bytes);
  c.set_point_count(static_cast<uint32_t>(points.size()));
  return m;
}

proto::ServerMessage labelMessage(uint32_t id, uint32_t revision, proto::LabelUpdate::Layer layer,
                                  size_t n, uint8_t label) {
  proto::ServerMessage m;
  proto::LabelUpdate& l = *m.mutable_labels();
  l.set_keyframe_id(id);
  l.set_revision(revision);
  l.set_layer(layer);
  l.set_labels(std::string(n, static_cast<char>(label)));
  l.set_confidences(std::string(n, static_cast<char>(128)));
  return m;
}

std::vector<const Message*> on(const std::vector<Message>& messages, Channel channel) {
  std::vector<const Message*> out;
  for (const Message& m : messages)
    if (m.channel == channel) out.push_back(&m);
  return out;
}

struct Point {
  float x, y, z, confidence;
  uint8_t red, green, blue, label, crf_label, dynamic;
};

std::vector<Point> pointsOf(const Message& m) {
  ::foxglove::PointCloud cloud;
  EXPECT_TRUE(cloud.ParseFromString(m.payload));
  EXPECT_EQ(cloud.point_stride(), PointLayout::kStride);
  std::vector<Point> out(cloud.data().size() / cloud.point_stride());
  for (size_t i = 0; i < out.size(); ++i) {
    const char* p = cloud.data().data() + i * cloud.point_stride();
    for (const auto& f : cloud.fields()) {
      if (f.type() == ::foxglove::PackedElementField::FLOAT32) {
        float v;
        std::memcpy(&v, p + f.offset(), 4);
        if (f.name() == "x") out[i].x = v;
        if (f.name() == "y") out[i].y = v;
        if (f.name() == "z") out[i].z = v;
        if (f.name() == "confidence") out[i].confidence = v;
      } else {
        const auto v = static_cast<uint8_t>(p[f.offset()]);
        if (f.name() == "red") out[i].red = v;
        if (f.name() == "green") out[i].green = v;
        if (f.name() == "blue") out[i].blue = v;
        if (f.name() == "label") out[i].label = v;
        if (f.name() == "crf_label") out[i].crf_label = v;
        if (f.name() == "dynamic") out[i].dynamic = v;
      }
    }
  }
  return out;
}

TEST(FoxgloveTranslator, AChunkIsAFrameAndACloudOfItsDecodedPoints) {
  Translator t;
  const map::ChunkPoints points = somePoints(500, 1);
  const map::ChunkPoints decoded = map::decodeChunk(map::encodeChunk(points).bytes);
  const std::vector<Message> out = t.translate(chunkMessage(3, 1, points, 2.0), 42);

  ASSERT_EQ(on(out, Channel::kTransforms).size(), 1u);
  ::foxglove::FrameTransforms tf;
  ASSERT_TRUE(tf.ParseFromString(on(out, Channel::kTransforms)[0]->payload));
  ASSERT_GE(tf.transforms_size(), 1);
  EXPECT_EQ(tf.transforms(0).parent_frame_id(), "world");
  EXPECT_EQ(tf.transforms(0).child_frame_id(), "keyframe_3");
  EXPECT_DOUBLE_EQ(tf.transforms(0).translation().x(), 3.0);
  EXPECT_NEAR(tf.transforms(0).rotation().z(), std::sqrt(0.5), 1e-12);
  EXPECT_EQ(tf.transforms(0).timestamp().nanos(), 42);

  ASSERT_EQ(on(out, Channel::kMap).size(), 1u);
  ::foxglove::PointCloud cloud;
  ASSERT_TRUE(cloud.ParseFromString(on(out, Channel::kMap)[0]->payload));
  EXPECT_EQ(cloud.frame_id(), "keyframe_3");
  const std::vector<Point> got = pointsOf(*on(out, Channel::kMap)[0]);
  ASSERT_EQ(got.size(), decoded.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_FLOAT_EQ(got[i].x, 2.0f * decoded.position[i].x());  // the Sim3 scale, applied
    EXPECT_FLOAT_EQ(got[i].z, 2.0f * decoded.position[i].z());
    EXPECT_EQ(got[i].red, decoded.rgb[i][0]);
    EXPECT_EQ(got[i].blue, decoded.rgb[i][2]);
    EXPECT_EQ(got[i].label, decoded.label[i]);
    EXPECT_EQ(got[i].crf_label, kNoLabel);
    EXPECT_EQ(got[i].dynamic, decoded.dynamic[i]);
    EXPECT_NEAR(got[i].confidence, decoded.confidence[i] / 255.0f, 1e-6);
  }
  ::foxglove::SceneUpdate scene;
  ASSERT_EQ(on(out, Channel::kScene).size(), 1u);
  ASSERT_TRUE(scene.ParseFromString(on(out, Channel::kScene)[0]->payload));
  ASSERT_GE(scene.entities_size(), 1);
  EXPECT_EQ(scene.entities(0).lines(0).points_size(), 1);  // the path through one keyframe
}

TEST(FoxgloveTranslator, LabelsRedrawTheCloudAndStaleOnesAreDropped) {
  Translator t;
  const map::ChunkPoints points = somePoints(300, 2);
  t.translate(chunkMessage(1, 1, points, 1.0), 1);
  const auto fused = t.translate(labelMessage(1, 1, proto::LabelUpdate::FUSED, 300, 4), 2);
  ASSERT_EQ(on(fused, Channel::kMap).size(), 1u);
  for (const Point& p : pointsOf(*on(fused, Channel::kMap)[0])) {
    EXPECT_EQ(p.label, 4);
    EXPECT_NEAR(p.confidence, 128 / 255.0f, 1e-6);
    EXPECT_EQ(p.crf_label, kNoLabel);
  }
  const auto crf = t.translate(labelMessage(1, 1, proto::LabelUpdate::CRF, 300, 2), 3);
  for (const Point& p : pointsOf(*on(crf, Channel::kMap)[0])) {
    EXPECT_EQ(p.label, 4);
    EXPECT_EQ(p.crf_label, 2);
  }
  EXPECT_TRUE(t.translate(labelMessage(1, 0, proto::LabelUpdate::FUSED, 300, 1), 4).empty());
  EXPECT_TRUE(t.translate(labelMessage(9, 1, proto::LabelUpdate::FUSED, 300, 1), 4).empty());
  EXPECT_THROW(t.translate(labelMessage(1, 1, proto::LabelUpdate::FUSED, 299, 1), 4),
               std::runtime_error);
}

TEST(FoxgloveTranslator, APoseUpdateMovesFramesAndANewScaleRedrawsItsCloud) {
  Translator t;
  t.translate(chunkMessage(1, 1, somePoints(100, 3), 1.0), 1);
  t.translate(chunkMessage(2, 1, somePoints(100, 4), 1.0), 1);
  proto::ServerMessage update;
  proto::KeyframePose& k1 = *update.mutable_poses()->add_keyframes();
  k1.set_keyframe_id(1);
  *k1.mutable_world_from_keyframe() = pose(5.0, 1.0);  // moved, same scale
  proto::KeyframePose& k2 = *update.mutable_poses()->add_keyframes();
  k2.set_keyframe_id(2);
  *k2.mutable_world_from_keyframe() = pose(2.0, 0.5);  // rescaled
  const std::vector<Message> out = t.translate(update, 7);
  ::foxglove::FrameTransforms tf;
  ASSERT_EQ(on(out, Channel::kTransforms).size(), 1u);
  ASSERT_TRUE(tf.ParseFromString(on(out, Channel::kTransforms)[0]->payload));
  EXPECT_DOUBLE_EQ(tf.transforms(0).translation().x(), 5.0);
  ASSERT_EQ(on(out, Channel::kMap).size(), 1u);
  EXPECT_EQ(on(out, Channel::kMap)[0]->key, 2u);
}

TEST(FoxgloveTranslator, EachTrackedFrameMovesTheCameraFrame) {
  Translator t;
  t.translate(chunkMessage(1, 1, somePoints(20, 3), 1.0), 1);
  proto::ServerMessage tracked;
  tracked.mutable_tracked()->set_frame_index(7);
  tracked.mutable_tracked()->set_tracking("initialising");
  EXPECT_TRUE(t.translate(tracked, 2).empty());  // no pose yet
  tracked.mutable_tracked()->set_tracking("ok");
  tracked.mutable_tracked()->set_has_pose(true);
  *tracked.mutable_tracked()->mutable_world_from_camera() = pose(3.0, 1.0);
  const std::vector<Message> out = t.translate(tracked, 3);
  ASSERT_EQ(out.size(), 1u);
  ::foxglove::FrameTransforms tf;
  ASSERT_TRUE(tf.ParseFromString(on(out, Channel::kTransforms).at(0)->payload));
  ASSERT_EQ(tf.transforms_size(), 1);
  EXPECT_EQ(tf.transforms(0).child_frame_id(), "camera");
  EXPECT_DOUBLE_EQ(tf.transforms(0).translation().x(), 3.0);
  // A late subscriber's tree has the camera where it was last tracked.
  ::foxglove::FrameTransforms tree;
  ASSERT_TRUE(tree.ParseFromString(on(t.current(), Channel::kTransforms).at(0)->payload));
  ASSERT_EQ(tree.transforms_size(), 2);
  EXPECT_DOUBLE_EQ(tree.transforms(1).translation().x(), 3.0);
}

TEST(FoxgloveTranslator, TheCurrentStateHoldsEachChannelsLatestAndAResetEmptiesTheMap) {
  Translator t;
  proto::ServerMessage hello;
  hello.mutable_hello()->set_session_id("abc");
  hello.mutable_hello()->mutable_camera()->set_width(320);
  hello.mutable_hello()->mutable_camera()->set_height(240);
  hello.mutable_hello()->mutable_camera()->set_fx(300);
  hello.mutable_hello()->mutable_camera()->set_fy(300);
  t.translate(hello, 1);
  t.translate(chunkMessage(1, 1, somePoints(50, 5), 1.0), 2);
  t.translate(chunkMessage(2, 1, somePoints(60, 6), 1.0), 3);
  t.translate(labelMessage(2, 1, proto::LabelUpdate::FUSED, 60, 3), 4);
  proto::ServerMessage preview;
  preview.mutable_preview()->set_keyframe_id(2);
  preview.mutable_preview()->set_mime_type("image/jpeg");
  preview.mutable_preview()->set_image("jpeg bytes");
  preview.mutable_preview()->set_segmentation("segmentation bytes");
  t.translate(preview, 5);

  const std::vector<Message> state = t.current();
  ASSERT_EQ(on(state, Channel::kStatus).size(), 1u);
  EXPECT_NE(on(state, Channel::kStatus)[0]->payload.find("\"abc\""), std::string::npos);
  ASSERT_EQ(on(state, Channel::kMap).size(), 2u);
  EXPECT_EQ(pointsOf(*on(state, Channel::kMap)[1])[0].label, 3);  // the latest labels
  EXPECT_EQ(on(state, Channel::kTransforms).size(), 1u);
  EXPECT_EQ(on(state, Channel::kImage).size(), 1u);
  EXPECT_EQ(on(state, Channel::kSegmentation).size(), 1u);
  ::foxglove::SceneUpdate scene;
  ASSERT_TRUE(scene.ParseFromString(on(state, Channel::kScene)[0]->payload));
  ASSERT_EQ(scene.entities_size(), 2);  // the path and the camera's frustum
  EXPECT_EQ(scene.entities(1).frame_id(), "camera");
  EXPECT_EQ(scene.entities(1).lines(0).points_size(), 16);

  proto::ServerMessage reset;
  reset.mutable_reset()->set_reason("lost");
  t.translate(reset, 6);
  EXPECT_TRUE(on(t.current(), Channel::kMap).empty());
}

}  // namespace
}  // namespace semap::foxglove

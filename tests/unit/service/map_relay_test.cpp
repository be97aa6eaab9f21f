#include "service/map_relay.h"

#include <gtest/gtest.h>

namespace semap::service {
namespace {

struct Recorder : Subscriber {
  std::vector<proto::ServerMessage> got;
  void send(Bytes message, const std::string&) override {
    proto::ServerMessage m;
    ASSERT_TRUE(m.ParseFromString(*message));
    got.push_back(m);
  }
  std::vector<proto::ServerMessage::BodyCase> kinds() const {
    std::vector<proto::ServerMessage::BodyCase> out;
    for (const auto& m : got) out.push_back(m.body_case());
    return out;
  }
};

proto::ServerMessage chunk(uint32_t id, uint32_t points) {
  proto::ServerMessage m;
  m.mutable_chunk()->set_keyframe_id(id);
  m.mutable_chunk()->set_point_count(points);
  m.mutable_chunk()->mutable_world_from_keyframe()->set_qw(1);
  return m;
}

proto::ServerMessage labels(uint32_t id, const std::string& values) {
  proto::ServerMessage m;
  m.mutable_labels()->set_keyframe_id(id);
  m.mutable_labels()->set_layer(proto::LabelUpdate::FUSED);
  m.mutable_labels()->set_labels(values);
  return m;
}

proto::ServerMessage poses(uint32_t id, double tx) {
  proto::ServerMessage m;
  auto& p = *m.mutable_poses()->add_keyframes();
  p.set_keyframe_id(id);
  p.mutable_world_from_keyframe()->set_qw(1);
  p.mutable_world_from_keyframe()->set_tx(tx);
  return m;
}

TEST(MapRelay, ALateSubscriberStartsFromTheCurrentMap) {
  MapRelay relay("s1", "1.0");
  auto early = std::make_shared<Recorder>();
  relay.subscribe(early);
  relay.publish(chunk(1, 10));
  relay.publish(chunk(2, 20));
  relay.publish(labels(1, "aaa"));
  relay.publish(labels(1, "bbb"));
  relay.publish(poses(1, 5.0));
  EXPECT_EQ(relay.points(), 30u);

  auto late = std::make_shared<Recorder>();
  relay.subscribe(late);
  using K = proto::ServerMessage::BodyCase;
  EXPECT_EQ(late->kinds(),
            (std::vector<K>{K::kHello, K::kChunk, K::kChunk, K::kLabels, K::kStatus}));
  EXPECT_EQ(late->got[0].hello().session_id(), "s1");
  EXPECT_EQ(late->got[1].chunk().world_from_keyframe().tx(), 5.0);  // moved by the pose update
  EXPECT_EQ(late->got[3].labels().labels(), "bbb");                 // the latest labels only
  // The early one saw every delta; the pose update it got lists every chunk's pose.
  ASSERT_EQ(early->got.back().body_case(), K::kPoses);
  EXPECT_EQ(early->got.back().poses().keyframes_size(), 2);

  proto::ServerMessage reset;
  reset.mutable_reset()->set_reason("lost");
  relay.publish(reset);
  EXPECT_EQ(relay.points(), 0u);
  // A snapshot restores the same state in a new relay.
  MapRelay copy("s1", "1.0");
  relay.publish(chunk(7, 70));
  copy.restore(relay.snapshot());
  EXPECT_EQ(copy.points(), 70u);
  EXPECT_THROW(copy.restore("\x05\0\0\0ab"), std::runtime_error);
  auto after_reset = std::make_shared<Recorder>();
  relay.subscribe(after_reset);
  EXPECT_EQ(after_reset->kinds(), (std::vector<K>{K::kHello, K::kChunk, K::kStatus}));
}

// A keyframe's provisional chunk, then its final one: a late subscriber gets the final chunk
// alone, and no labels of the chunk it replaced.
TEST(MapRelay, ANewRevisionOfAChunkReplacesItAndItsLabels) {
  MapRelay relay("s1", "1.0");
  proto::ServerMessage provisional = chunk(4, 10);
  provisional.mutable_chunk()->set_revision(1);
  provisional.mutable_chunk()->set_provisional(true);
  relay.publish(provisional);
  relay.publish(labels(4, "old"));
  proto::ServerMessage final = chunk(4, 12);
  final.mutable_chunk()->set_revision(2);
  relay.publish(final);
  auto late = std::make_shared<Recorder>();
  relay.subscribe(late);
  using K = proto::ServerMessage::BodyCase;
  ASSERT_EQ(late->kinds(), (std::vector<K>{K::kHello, K::kChunk, K::kStatus}));
  EXPECT_EQ(late->got[1].chunk().revision(), 2u);
  EXPECT_FALSE(late->got[1].chunk().provisional());
  EXPECT_EQ(relay.points(), 12u);
}

TEST(MapRelay, ForgetsSubscribersThatLeave) {
  MapRelay relay("s1", "1.0");
  auto a = std::make_shared<Recorder>(), b = std::make_shared<Recorder>();
  relay.subscribe(a);
  relay.subscribe(b);
  EXPECT_EQ(relay.subscribers(), 2u);
  relay.unsubscribe(a.get());
  b.reset();  // gone without unsubscribing (a dropped connection)
  relay.publish(chunk(1, 1));
  EXPECT_EQ(relay.subscribers(), 0u);
  EXPECT_EQ(a->got.size(), 2u);  // Hello and status only
}

}  // namespace
}  // namespace semap::service

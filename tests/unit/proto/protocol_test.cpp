// The wire protocol compiles and round-trips; its envelope tells messages apart.
#include <gtest/gtest.h>

#include "semap.pb.h"

namespace semap::proto {
namespace {

TEST(Protocol, ServerMessageRoundTrips) {
  ServerMessage out;
  KeyframeChunk* chunk = out.mutable_chunk();
  chunk->set_keyframe_id(7);
  chunk->set_revision(3);
  chunk->mutable_world_from_keyframe()->set_qw(1.0);
  chunk->mutable_world_from_keyframe()->set_scale(0.5);
  chunk->set_draco(std::string("\x00\x01\x02", 3));
  chunk->set_point_count(1);
  const std::string bytes = out.SerializeAsString();

  ServerMessage in;
  ASSERT_TRUE(in.ParseFromString(bytes));
  ASSERT_EQ(in.body_case(), ServerMessage::kChunk);
  EXPECT_EQ(in.chunk().keyframe_id(), 7u);
  EXPECT_EQ(in.chunk().world_from_keyframe().scale(), 0.5);
  EXPECT_EQ(in.chunk().draco().size(), 3u);
}

TEST(Protocol, GarbageDoesNotParseAsAMessage) {
  ServerMessage in;
  EXPECT_FALSE(in.ParseFromString(std::string("\xff\xff\xff\xff\xff", 5)));
}

}  // namespace
}  // namespace semap::proto

#include "service/send_queue.h"

#include <gtest/gtest.h>

namespace semap::service {
namespace {

Bytes bytes(const std::string& s) { return std::make_shared<const std::string>(s); }

TEST(SendQueue, CoalescesSupersededMessagesAndKeepsTheRestInOrder) {
  SendQueue q(1000);
  ASSERT_TRUE(q.push(bytes("chunk 1"), "chunk/1"));
  ASSERT_TRUE(q.push(bytes("status a"), "status"));
  ASSERT_TRUE(q.push(bytes("labels 1 a"), "labels/1/1"));
  ASSERT_TRUE(q.push(bytes("reset"), ""));
  ASSERT_TRUE(q.push(bytes("reset"), ""));  // never coalesced
  ASSERT_TRUE(q.push(bytes("status b"), "status"));
  ASSERT_TRUE(q.push(bytes("labels 1 b"), "labels/1/1"));
  EXPECT_EQ(q.coalesced(), 2u);
  std::vector<std::string> out;
  while (Bytes b = q.pop()) out.push_back(*b);
  // The newer message goes to the back: it never overtakes the chunk it refers to.
  EXPECT_EQ(out, (std::vector<std::string>{"chunk 1", "reset", "reset", "status b", "labels 1 b"}));
  EXPECT_EQ(q.bytes(), 0u);
}

TEST(SendQueue, RefusesToGrowPastItsBound) {
  SendQueue q(100);
  ASSERT_TRUE(q.push(bytes(std::string(60, 'a')), "chunk/1"));
  EXPECT_FALSE(q.push(bytes(std::string(60, 'b')), "chunk/2"));
  EXPECT_TRUE(q.push(bytes(std::string(90, 'c')), "chunk/1"));  // replaces, so it fits
  EXPECT_EQ(q.bytes(), 90u);
  SendQueue empty(10);
  EXPECT_TRUE(empty.push(bytes(std::string(50, 'x')), ""));  // one message always goes
}

}  // namespace
}  // namespace semap::service

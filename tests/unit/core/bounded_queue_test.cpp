#include "core/bounded_queue.h"

#include <gtest/gtest.h>

namespace semap {
namespace {

TEST(BoundedQueue, EvictingPushKeepsTheNewestAndSaysWhatItDropped) {
  BoundedQueue<int> queue(2);
  EXPECT_EQ(queue.pushEvictingOldest(1), 0);
  EXPECT_EQ(queue.pushEvictingOldest(2), 0);
  EXPECT_EQ(queue.pushEvictingOldest(3), 1);  // 1 goes
  EXPECT_EQ(queue.pushEvictingOldest(4), 1);  // 2 goes
  EXPECT_FALSE(queue.tryPush(5));
  queue.close();
  EXPECT_EQ(queue.pushEvictingOldest(6), -1);
  EXPECT_EQ(queue.pop(), 3);
  EXPECT_EQ(queue.pop(), 4);
  EXPECT_EQ(queue.pop(), std::nullopt);
}

}  // namespace
}  // namespace semap

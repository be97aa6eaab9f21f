// Per-client limits: connection slots per address, the request token bucket (burst, refusal
// with the wait until the next token, refill), and forgetting clients that have gone.
#include "net/client_limits.h"

#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

namespace semap::net {
namespace {
using namespace std::chrono_literals;

TEST(ClientLimits, ConnectionsAreCountedPerAddress) {
  auto limits = ClientLimits::create({.max_connections_per_client = 2});
  auto a1 = limits->openConnection("10.0.0.1");
  auto a2 = limits->openConnection("10.0.0.1");
  ASSERT_TRUE(a1 && a2);
  EXPECT_EQ(limits->openConnection("10.0.0.1"), nullptr);  // a third from the same client
  EXPECT_NE(limits->openConnection("10.0.0.2"), nullptr);  // another client is not affected
  a1.reset();
  EXPECT_NE(limits->openConnection("10.0.0.1"), nullptr);  // a slot came back
}

TEST(ClientLimits, ZeroMeansNoLimit) {
  auto limits = ClientLimits::create({.max_connections_per_client = 0, .requests_per_second = 0});
  std::vector<std::shared_ptr<void>> held;
  for (int i = 0; i < 1000; ++i) held.push_back(limits->openConnection("10.0.0.1"));
  for (const auto& h : held) EXPECT_NE(h, nullptr);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(limits->admitRequest("10.0.0.1"), 0);
}

TEST(ClientLimits, ABurstThenTheRate) {
  auto limits = ClientLimits::create({.requests_per_second = 4, .request_burst = 3});
  const auto t0 = ClientLimits::Clock::now();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(limits->admitRequest("c", t0), 0) << i;
  // Empty: the next token is a quarter of a second away.
  EXPECT_NEAR(limits->admitRequest("c", t0), 0.25, 1e-9);
  EXPECT_NEAR(limits->admitRequest("c", t0 + 100ms), 0.15, 1e-9);
  EXPECT_EQ(limits->admitRequest("c", t0 + 250ms), 0);  // refilled by one
  EXPECT_GT(limits->admitRequest("c", t0 + 250ms), 0);
  // A long pause refills up to the burst, no further.
  const auto later = t0 + 1h;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(limits->admitRequest("c", later), 0) << i;
  EXPECT_GT(limits->admitRequest("c", later), 0);
  EXPECT_EQ(limits->admitRequest("someone else", later), 0);
}

TEST(ClientLimits, ClientsThatLeftAreForgotten) {
  auto limits = ClientLimits::create({.requests_per_second = 1000, .request_burst = 2});
  for (int i = 0; i < 300; ++i) limits->openConnection("10.1.0." + std::to_string(i));
  // Each handle died at once, with its bucket full: nothing is kept.
  EXPECT_EQ(limits->trackedClients(), 0u);
  auto held = limits->openConnection("10.2.0.1");
  EXPECT_EQ(limits->trackedClients(), 1u);
  // One that left with its bucket drained is swept once its bucket would be full again.
  limits->admitRequest("10.3.0.1");
  limits->admitRequest("10.3.0.1");
  EXPECT_EQ(limits->trackedClients(), 2u);
  std::this_thread::sleep_for(10ms);  // 1000 tokens per second: full again
  for (int i = 0; i < 256; ++i) limits->openConnection("10.4.0.1");
  EXPECT_EQ(limits->trackedClients(), 1u);  // only the client still connected
}

TEST(ClientLimits, OptionsAreValidated) {
  EXPECT_THROW(ClientLimits::create({.max_connections_per_client = -1}), std::invalid_argument);
  EXPECT_THROW(ClientLimits::create({.requests_per_second = -1}), std::invalid_argument);
  EXPECT_THROW(ClientLimits::create({.requests_per_second = 5, .request_burst = 0.5}),
               std::invalid_argument);
}

}  // namespace
}  // namespace semap::net

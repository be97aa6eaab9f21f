// The client behind a trusted proxy: read from the right, forged entries on the left never
// used, untrusted peers' headers ignored, RFC 7239 syntax (quotes, ports, IPv6 brackets,
// obfuscated nodes) and networks of both families.
#include "net/forwarded.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace semap::net {
namespace {

TEST(TrustedProxies, NetworksOfBothFamilies) {
  const TrustedProxies p({"10.0.0.0/8", "192.168.1.7", "fd00::/8", "::1"});
  EXPECT_TRUE(p.contains("10.200.3.4"));
  EXPECT_FALSE(p.contains("11.0.0.1"));
  EXPECT_TRUE(p.contains("192.168.1.7"));
  EXPECT_FALSE(p.contains("192.168.1.8"));
  EXPECT_TRUE(p.contains("fd12:3456::1"));
  EXPECT_FALSE(p.contains("fe80::1"));
  EXPECT_TRUE(p.contains("::1"));
  EXPECT_TRUE(p.contains("::ffff:10.1.2.3"));  // IPv4-mapped is IPv4
  EXPECT_FALSE(p.contains("not an address"));
  EXPECT_TRUE(TrustedProxies({"0.0.0.0/0"}).contains("8.8.8.8"));
  EXPECT_TRUE(TrustedProxies().empty());
  for (const char* bad : {"10.0.0.0/33", "10.0.0.0/", "10.0.0.0/8x", "proxy.local", "::1/129"})
    EXPECT_THROW(TrustedProxies({bad}), std::invalid_argument) << bad;
}

TEST(TrustedProxies, TheClientIsTheFirstUntrustedHopFromTheRight) {
  const TrustedProxies p({"127.0.0.1", "10.0.0.0/8"});
  // nginx appends the address it saw; "6.6.6.6" is what the client claimed.
  EXPECT_EQ(p.clientOf("127.0.0.1", std::nullopt, "6.6.6.6, 203.0.113.9"), "203.0.113.9");
  // Two proxies in a row: the inner one's address is trusted too.
  EXPECT_EQ(p.clientOf("127.0.0.1", std::nullopt, "203.0.113.9, 10.1.1.1"), "203.0.113.9");
  EXPECT_EQ(p.clientOf("127.0.0.1", std::nullopt, "10.1.1.1"), "10.1.1.1");  // all trusted
  EXPECT_EQ(p.clientOf("127.0.0.1", std::nullopt, std::nullopt), "127.0.0.1");
  // The nearest hop is not an address: nothing to the left of it can be trusted.
  EXPECT_EQ(p.clientOf("127.0.0.1", std::nullopt, "203.0.113.9, garbage"), "127.0.0.1");
  // A peer that is not trusted has its headers ignored.
  EXPECT_EQ(p.clientOf("198.51.100.2", std::nullopt, "203.0.113.9"), "198.51.100.2");
  EXPECT_EQ(p.clientOf("198.51.100.2", "for=203.0.113.9", std::nullopt), "198.51.100.2");
  // Ports are not part of the client.
  EXPECT_EQ(p.clientOf("127.0.0.1", std::nullopt, "203.0.113.9:5123"), "203.0.113.9");
}

TEST(TrustedProxies, ForwardedHeaderSyntax) {
  EXPECT_EQ(forwardedFor(R"(for=192.0.2.60;proto=http;by=203.0.113.43)"),
            std::vector<std::string>{"192.0.2.60"});
  EXPECT_EQ(forwardedFor(R"(For="[2001:db8:cafe::17]:4711", for=198.51.100.17)"),
            (std::vector<std::string>{"2001:db8:cafe::17", "198.51.100.17"}));
  EXPECT_EQ(forwardedFor("for=_hidden, for=unknown, proto=https"),
            (std::vector<std::string>{"", "", ""}));
  const TrustedProxies p({"127.0.0.1"});
  // Forwarded wins over X-Forwarded-For when both are sent.
  EXPECT_EQ(p.clientOf("127.0.0.1", "for=192.0.2.60", "203.0.113.9"), "192.0.2.60");
  EXPECT_EQ(p.clientOf("127.0.0.1", R"(for="[2001:db8::1]:80")", std::nullopt), "2001:db8::1");
  EXPECT_EQ(p.clientOf("127.0.0.1", "for=_hidden", std::nullopt), "127.0.0.1");
}

}  // namespace
}  // namespace semap::net

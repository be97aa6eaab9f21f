// foxglove.websocket.v1 as semap speaks it: the advertisement names each channel's schema (a
// FileDescriptorSet that holds the message), message data frames are laid out as the spec
// says, and client ops parse or are refused with a reason.
#include "foxglove/ws_protocol.h"

#include <google/protobuf/descriptor.pb.h>
#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>

namespace semap::foxglove {
namespace {

std::string base64Decode(std::string_view text) {
  std::string out;
  uint32_t value = 0;
  int bits = 0;
  for (const char c : text) {
    const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* at = std::strchr(digits, c);
    if (c == '=' || at == nullptr) break;
    value = (value << 6) | static_cast<uint32_t>(at - digits);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((value >> bits) & 0xff);
    }
  }
  return out;
}

TEST(FoxgloveProtocol, AdvertisesEveryChannelWithASchemaThatHoldsItsMessage) {
  const nlohmann::json a = nlohmann::json::parse(advertise());
  EXPECT_EQ(a["op"], "advertise");
  ASSERT_EQ(a["channels"].size(), kChannelCount);
  for (const nlohmann::json& c : a["channels"]) {
    const std::string name = c["schemaName"];
    if (c["schemaEncoding"] == "jsonschema") {
      EXPECT_EQ(c["encoding"], "json");
      EXPECT_TRUE(nlohmann::json::parse(c["schema"].get<std::string>()).contains("properties"));
      continue;
    }
    EXPECT_EQ(c["encoding"], "protobuf");
    google::protobuf::FileDescriptorSet set;
    ASSERT_TRUE(set.ParseFromString(base64Decode(c["schema"].get<std::string>()))) << name;
    bool found = false, has_timestamp = false;
    for (const auto& file : set.file()) {
      has_timestamp |= file.name() == "google/protobuf/timestamp.proto";
      for (const auto& message : file.message_type())
        found |= file.package() + "." + message.name() == name;
    }
    EXPECT_TRUE(found) << name;
    EXPECT_TRUE(has_timestamp) << name << ": its imports are in the set";
  }
}

TEST(FoxgloveProtocol, MessageDataIsOpcodeSubscriptionTimeThenPayload) {
  const std::string frame = messageData(0x01020304, 0x1122334455667788ull, "abc");
  ASSERT_EQ(frame.size(), 16u);
  EXPECT_EQ(frame[0], 1);
  EXPECT_EQ(frame.substr(1, 4), std::string("\x04\x03\x02\x01", 4));
  EXPECT_EQ(frame.substr(5, 8), std::string("\x88\x77\x66\x55\x44\x33\x22\x11", 8));
  EXPECT_EQ(frame.substr(13), "abc");
}

TEST(FoxgloveProtocol, ClientOpsParseOrAreRefusedWithAReason) {
  const ClientOp sub = parseClientOp(
      R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":6}]})");
  ASSERT_EQ(sub.subscribe.size(), 2u);
  EXPECT_EQ(sub.subscribe[0], std::make_pair(7u, Channel::kMap));
  EXPECT_EQ(sub.subscribe[1], std::make_pair(8u, Channel::kStatus));
  EXPECT_EQ(parseClientOp(R"({"op":"unsubscribe","subscriptionIds":[7,8]})").unsubscribe,
            (std::vector<uint32_t>{7, 8}));
  EXPECT_EQ(parseClientOp(R"({"op":"getParameters","parameterNames":[]})").op, "getParameters");
  for (const char* bad : {"", "not json", "[]", R"({"op":3})", R"({"op":"subscribe"})",
                          R"({"op":"subscribe","subscriptions":[{"id":1}]})",
                          R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
                          R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":7}]})",
                          R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":0}]})",
                          R"({"op":"unsubscribe","subscriptionIds":[4294967296]})",
                          R"({"op":"unsubscribe","subscriptionIds":"1"})"})
    EXPECT_THROW(parseClientOp(bad), std::invalid_argument) << bad;
}

TEST(FoxgloveProtocol, ServerInfoAndStatusAreJsonOps) {
  const nlohmann::json info = nlohmann::json::parse(serverInfo("semap 1", "abc"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["sessionId"], "abc");
  EXPECT_TRUE(info["capabilities"].empty());  // semap only publishes
  const nlohmann::json status = nlohmann::json::parse(statusMessage(StatusLevel::kError, "no"));
  EXPECT_EQ(status["level"], 2);
  EXPECT_EQ(status["message"], "no");
}

}  // namespace
}  // namespace semap::foxglove

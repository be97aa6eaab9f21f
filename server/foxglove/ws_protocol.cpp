#include "foxglove/ws_protocol.h"

#include <algorithm>
#include <nlohmann/json.hpp>

namespace semap::foxglove {
namespace {

using nlohmann::json;

std::string base64Encode(std::string_view bytes) {
  static constexpr char kDigits[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    uint32_t v = 0;
    for (size_t k = 0; k < 3; ++k) v = (v << 8) | (k < n ? static_cast<uint8_t>(bytes[i + k]) : 0u);
    for (size_t k = 0; k < 4; ++k) out += k <= n ? kDigits[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

// A JSON number that is a uint32: ids on the wire.
uint32_t idOf(const json& value, std::string_view what) {
  if (!value.is_number_unsigned() || value.get<uint64_t>() > UINT32_MAX)
    throw std::invalid_argument(std::string(what) + " must be an integer from 0 to 2^32-1");
  return value.get<uint32_t>();
}

const json& member(const json& object, const char* name, std::string_view op) {
  const auto it = object.find(name);
  if (it == object.end())
    throw std::invalid_argument(std::string(op) + " without \"" + name + "\"");
  return *it;
}

}  // namespace

uint32_t channelId(Channel channel) { return static_cast<uint32_t>(channel) + 1; }

std::string serverInfo(std::string_view server_name, std::string_view session_id) {
  return json{{"op", "serverInfo"},
              {"name", server_name},
              {"capabilities", json::array()},
              {"supportedEncodings", json::array()},
              {"metadata", json::object()},
              {"sessionId", session_id}}
      .dump();
}

std::string advertise() {
  json list = json::array();
  for (const ChannelInfo& c : channels()) {
    const std::string& schema = schemaOf(c.channel);
    list.push_back({{"id", channelId(c.channel)},
                    {"topic", c.topic},
                    {"encoding", c.encoding},
                    {"schemaName", c.schema_name},
                    // A FileDescriptorSet is binary: the protocol carries it in base64.
                    {"schema", c.schema_encoding == "protobuf" ? base64Encode(schema) : schema},
                    {"schemaEncoding", c.schema_encoding}});
  }
  return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string statusMessage(StatusLevel level, std::string_view message) {
  return json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}.dump();
}

std::string messageData(uint32_t subscription_id, uint64_t time_ns, std::string_view payload) {
  std::string frame(1 + 4 + 8, '\0');
  frame[0] = 1;
  for (int i = 0; i < 4; ++i) frame[1 + i] = static_cast<char>(subscription_id >> (8 * i));
  for (int i = 0; i < 8; ++i) frame[5 + i] = static_cast<char>(time_ns >> (8 * i));
  frame.append(payload);
  return frame;
}

ClientOp parseClientOp(std::string_view text) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("op") || !j["op"].is_string())
    throw std::invalid_argument("not a JSON object with an \"op\"");
  ClientOp op{.op = j["op"].get<std::string>()};
  if (op.op == "subscribe") {
    const json& list = member(j, "subscriptions", op.op);
    if (!list.is_array())
      throw std::invalid_argument("subscribe's \"subscriptions\" is not a list");
    for (const json& s : list) {
      if (!s.is_object()) throw std::invalid_argument("a subscription is not an object");
      const uint32_t id = idOf(member(s, "id", op.op), "a subscription's id");
      const uint32_t channel = idOf(member(s, "channelId", op.op), "a channelId");
      if (channel == 0 || channel > kChannelCount)
        throw std::invalid_argument("no channel " + std::to_string(channel));
      op.subscribe.emplace_back(id, static_cast<Channel>(channel - 1));
    }
  } else if (op.op == "unsubscribe") {
    const json& list = member(j, "subscriptionIds", op.op);
    if (!list.is_array())
      throw std::invalid_argument("unsubscribe's \"subscriptionIds\" is not a list");
    for (const json& id : list) op.unsubscribe.push_back(idOf(id, "a subscription id"));
  }
  return op;
}

}  // namespace semap::foxglove

// The messages of Foxglove's WebSocket protocol (foxglove.websocket.v1) that semap speaks
// (docs/architecture.md §9): the server's JSON ops (serverInfo, advertise, status), its binary
// message data, and the client's ops. semap only publishes: a client may subscribe and
// unsubscribe; every other op is answered with a status message.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "foxglove/channels.h"

namespace semap::foxglove {

inline constexpr std::string_view kSubprotocol = "foxglove.websocket.v1";

// Channel ids on the wire: Channel's index + 1.
uint32_t channelId(Channel channel);

std::string serverInfo(std::string_view server_name, std::string_view session_id);
std::string advertise();  // every channel, with its schema
enum class StatusLevel : int { kInfo = 0, kWarning = 1, kError = 2 };
std::string statusMessage(StatusLevel level, std::string_view message);
// A MESSAGE_DATA frame (opcode 1): subscription id, time in nanoseconds, payload.
std::string messageData(uint32_t subscription_id, uint64_t time_ns, std::string_view payload);

struct ClientOp {
  std::string op;
  // subscribe: (subscription id, channel) pairs.
  std::vector<std::pair<uint32_t, Channel>> subscribe;
  // unsubscribe: subscription ids.
  std::vector<uint32_t> unsubscribe;
};

// What a client's text message asks. Throws std::invalid_argument, saying why, for text that
// is not a JSON op, for a subscribe or unsubscribe with fields missing or of the wrong type,
// and for a channel id that was not advertised. Other ops parse with only `op` set.
ClientOp parseClientOp(std::string_view text);

}  // namespace semap::foxglove

// What a Foxglove client sends (foxglove.websocket.v1 JSON ops): text is either refused with
// std::invalid_argument or parsed into an op whose subscriptions name advertised channels,
// and which means the same when written out and parsed again.
#include <nlohmann/json.hpp>

#include "foxglove/ws_protocol.h"
#include "fuzz_check.h"

using namespace semap;

namespace {

std::string written(const foxglove::ClientOp& op) {
  nlohmann::json j{{"op", op.op}};
  if (op.op == "subscribe") {
    j["subscriptions"] = nlohmann::json::array();
    for (const auto& [id, channel] : op.subscribe)
      j["subscriptions"].push_back({{"id", id}, {"channelId", foxglove::channelId(channel)}});
  } else if (op.op == "unsubscribe") {
    j["subscriptionIds"] = op.unsubscribe;
  }
  return j.dump();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  foxglove::ClientOp op;
  try {
    op = foxglove::parseClientOp(fuzz::text(data, size));
  } catch (const std::invalid_argument&) {
    return 0;
  }
  for (const auto& [id, channel] : op.subscribe)
    fuzz::check(static_cast<size_t>(channel) < foxglove::kChannelCount, "a channel not advertised");
  fuzz::check(op.subscribe.empty() || op.op == "subscribe", "subscriptions outside a subscribe");
  fuzz::check(op.unsubscribe.empty() || op.op == "unsubscribe", "ids outside an unsubscribe");
  const foxglove::ClientOp again = foxglove::parseClientOp(written(op));
  fuzz::check(
      again.op == op.op && again.subscribe == op.subscribe && again.unsubscribe == op.unsubscribe,
      "an op written out and parsed again changed");
  return 0;
}

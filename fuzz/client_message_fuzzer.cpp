// What a WebSocket subscriber sends: only a binary ClientMessage is accepted, and an
// accepted one means the same after it is written out again.
#include <google/protobuf/util/message_differencer.h>

#include "fuzz_check.h"
#include "net/websocket_session.h"

using namespace semap;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  // The first byte says which kind of frame carried the rest (even: binary, odd: text).
  const bool binary = data[0] % 2 == 0;
  const std::string_view bytes = fuzz::text(data + 1, size - 1);
  const std::optional<proto::ClientMessage> message = net::parseClientMessage(binary, bytes);
  if (!binary) fuzz::check(!message, "a text frame was accepted");
  if (!message) return 0;
  const std::optional<proto::ClientMessage> again =
      net::parseClientMessage(true, message->SerializeAsString());
  fuzz::check(again && google::protobuf::util::MessageDifferencer::Equals(*message, *again),
              "ClientMessage round trip changed it");
  return 0;
}

// A session's saved stream (DATA/sessions/ID/stream.bin, read back for a later viewer; a
// crash or a full disk may have cut it): bytes that restore give a map whose own snapshot
// restores to the same snapshot, and a late subscriber receives messages that parse.
#include <memory>
#include <vector>

#include "fuzz_check.h"
#include "service/map_relay.h"

using namespace semap;

namespace {

struct Collector : service::Subscriber {
  std::vector<std::string> messages;
  void send(service::Bytes message, const std::string&) override { messages.push_back(*message); }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  service::MapRelay relay("0123456789ab", "fuzz");
  try {
    relay.restore(fuzz::text(data, size));
  } catch (const std::runtime_error&) {
    return 0;
  }
  const std::string snapshot = relay.snapshot();
  service::MapRelay again("0123456789ab", "fuzz");
  again.restore(snapshot);  // throws (uncaught: a finding) if the relay wrote a bad snapshot
  fuzz::check(again.snapshot() == snapshot, "restore(snapshot()) changed the map");
  fuzz::check(again.points() == relay.points(), "restore changed the point count");

  const auto subscriber = std::make_shared<Collector>();
  relay.subscribe(subscriber);
  for (const std::string& bytes : subscriber->messages) {
    proto::ServerMessage message;
    fuzz::check(message.ParseFromString(bytes), "a subscriber got a message that does not parse");
  }
  return 0;
}

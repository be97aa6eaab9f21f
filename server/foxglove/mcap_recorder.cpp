#include "foxglove/mcap_recorder.h"

#include <chrono>
#include <map>

namespace semap::foxglove {

McapRecorder::McapRecorder(const std::filesystem::path& path) : writer_(path) {
  std::map<std::string_view, uint16_t> schema_ids;  // channels of one schema share it
  for (const ChannelInfo& c : channels()) {
    auto [it, added] = schema_ids.emplace(c.schema_name, 0);
    if (added)
      it->second = writer_.addSchema(c.schema_name, c.schema_encoding, schemaOf(c.channel));
    channel_ids_[static_cast<size_t>(c.channel)] =
        writer_.addChannel(it->second, c.topic, c.encoding);
  }
}

void McapRecorder::record(const proto::ServerMessage& message, uint64_t time_ns) {
  if (closed_) return;
  for (const Message& m : translator_.translate(message, time_ns))
    writer_.write(channel_ids_[static_cast<size_t>(m.channel)], m.time_ns, m.time_ns, m.payload);
}

void McapRecorder::close() {
  closed_ = true;
  writer_.close();
}

uint64_t nowNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

}  // namespace semap::foxglove

// A session's stream recorded as map.mcap (docs/architecture.md §9): every message on the
// Foxglove channels (channels.h) with the time it was made, so that the file replays the
// session as the live endpoint showed it, and its last clouds and transforms are the final map.
#pragma once

#include <array>
#include <filesystem>

#include "foxglove/mcap_writer.h"
#include "foxglove/translator.h"

namespace semap::foxglove {

class McapRecorder {
 public:
  // Throws std::runtime_error if `path` cannot be written.
  explicit McapRecorder(const std::filesystem::path& path);

  // Records what `message` means on the Foxglove channels, stamped `time_ns`; nothing once
  // closed.
  void record(const proto::ServerMessage& message, uint64_t time_ns);
  // Ends the file; throws std::runtime_error if it could not be written.
  void close();
  uint64_t messages() const { return writer_.messages(); }

 private:
  McapWriter writer_;
  bool closed_ = false;
  Translator translator_;
  std::array<uint16_t, kChannelCount> channel_ids_{};
};

// Nanoseconds since the Unix epoch: the clock of live messages and recordings.
uint64_t nowNs();

}  // namespace semap::foxglove

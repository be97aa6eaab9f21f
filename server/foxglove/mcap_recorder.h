// A session's stream recorded as map.mcap (docs/architecture.md §9): the messages on the
// Foxglove channels (channels.h) with the time each was written, so that the file replays the
// session as the live endpoint showed it, and its last clouds and transforms are the final map.
//
// Fusion relabels a keyframe's points again with every neighbour that sees them, and each time
// the whole cloud is sent anew: recorded as it comes, a file holds each cloud some 13 times
// (`semap map` of a 300-frame synthetic room: 188 MB against map.ply's 14 MB). A keyframe's
// cloud is therefore written at most once per `cloud_interval_s` (5 s: 33 MB); a newer one
// waits, the latest winning, and every keyframe's last cloud is written by close().
#pragma once

#include <array>
#include <filesystem>
#include <map>

#include "foxglove/clock.h"
#include "foxglove/mcap_writer.h"
#include "foxglove/translator.h"

namespace semap::foxglove {

struct McapRecorderOptions {  // not JSON: the recording's fixed policy
  double cloud_interval_s = 5.0;
};

class McapRecorder {
 public:
  // Throws std::runtime_error if `path` cannot be written.
  explicit McapRecorder(const std::filesystem::path& path, McapRecorderOptions options = {});

  // Records what `message` means on the Foxglove channels, stamped `time_ns`; nothing once
  // closed.
  void record(const proto::ServerMessage& message, uint64_t time_ns);
  // Writes the clouds still waiting, then ends the file; throws std::runtime_error if it
  // could not be written.
  void close();
  // Records the session's last status, closes the file and moves it to `destination` (the
  // snapshot it joins).
  void finish(const proto::ServerMessage& last_status, const std::filesystem::path& destination);
  uint64_t messages() const { return writer_.messages(); }

 private:
  void write(const Message& m);
  // Writes the waiting clouds whose keyframe's interval has passed at `now_ns` (all of them:
  // `all`), stamped `now_ns`.
  void writeWaitingClouds(uint64_t now_ns, bool all);

  McapRecorderOptions options_;
  std::filesystem::path path_;
  McapWriter writer_;
  bool closed_ = false;
  Translator translator_;
  std::array<uint16_t, kChannelCount> channel_ids_{};
  std::map<uint32_t, Message> waiting_;         // by keyframe: its newest unwritten cloud
  std::map<uint32_t, uint64_t> cloud_written_;  // by keyframe: when its cloud was last written
  uint64_t last_time_ns_ = 0;
};

}  // namespace semap::foxglove

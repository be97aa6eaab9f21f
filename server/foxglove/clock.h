// The one clock of semap's Foxglove messages (docs/architecture.md §9): nanoseconds since the
// Unix epoch, as live Foxglove data and recordings stamp their messages, both as the log time
// and inside each message.
#pragma once

#include <google/protobuf/timestamp.pb.h>

#include <chrono>
#include <cstdint>

namespace semap::foxglove {

inline uint64_t nowNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

inline void setTimestamp(google::protobuf::Timestamp* t, uint64_t time_ns) {
  t->set_seconds(static_cast<int64_t>(time_ns / 1000000000u));
  t->set_nanos(static_cast<int32_t>(time_ns % 1000000000u));
}

}  // namespace semap::foxglove

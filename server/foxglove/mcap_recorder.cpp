#include "foxglove/mcap_recorder.h"

#include "foxglove/PointCloud.pb.h"
#include "foxglove/clock.h"

namespace semap::foxglove {

McapRecorder::McapRecorder(const std::filesystem::path& path, McapRecorderOptions options)
    : options_(options), path_(path), writer_(path) {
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
  last_time_ns_ = std::max(last_time_ns_, time_ns);
  for (Message& m : translator_.translate(message, time_ns)) {
    if (m.channel == Channel::kMap)
      waiting_.insert_or_assign(m.key, std::move(m));
    else
      write(m);
  }
  writeWaitingClouds(last_time_ns_, false);
}

void McapRecorder::close() {
  if (closed_) return;
  writeWaitingClouds(last_time_ns_, true);
  closed_ = true;
  writer_.close();
}

void McapRecorder::finish(const proto::ServerMessage& last_status,
                          const std::filesystem::path& destination) {
  record(last_status, nowNs());
  close();
  std::filesystem::rename(path_, destination);
}

void McapRecorder::write(const Message& m) {
  writer_.write(channel_ids_[static_cast<size_t>(m.channel)], m.time_ns, m.time_ns, m.payload);
}

void McapRecorder::writeWaitingClouds(uint64_t now_ns, bool all) {
  const auto interval_ns = static_cast<uint64_t>(options_.cloud_interval_s * 1e9);
  for (auto it = waiting_.begin(); it != waiting_.end();) {
    const auto written = cloud_written_.find(it->first);
    if (!all && written != cloud_written_.end() && now_ns < written->second + interval_ns) {
      ++it;
      continue;
    }
    Message& cloud = it->second;
    if (cloud.time_ns != now_ns) {
      // Written later than it was made: stamped with when it is written, so that log times
      // rise through the file and the cloud's own time is its log time.
      ::foxglove::PointCloud restamped;
      restamped.ParseFromString(cloud.payload);
      setTimestamp(restamped.mutable_timestamp(), now_ns);
      cloud.payload = restamped.SerializeAsString();
      cloud.time_ns = now_ns;
    }
    write(cloud);
    cloud_written_[it->first] = now_ns;
    it = waiting_.erase(it);
  }
}

}  // namespace semap::foxglove

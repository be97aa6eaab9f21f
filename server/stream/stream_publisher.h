// Turns a mapping session's events (pipeline::MapPublisher) into the stream's messages
// (docs/architecture.md §9): a KeyframeChunk per keyframe (Draco, points in the keyframe's own
// frame), LabelUpdates for the chunks whose labels changed (in each chunk's decoded point order),
// PoseUpdates, MapReset, a FramePreview per keyframe, and SessionStatus with progress.
//
// Thread-safe: the semantic thread calls the MapPublisher side, the reading thread progress();
// the sink is called by one thread at a time.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "core/class_set.h"
#include "core/latency.h"
#include "map/draco_chunk.h"
#include "pipeline/mapping_session.h"
#include "semap.pb.h"
#include "stream/live_clock.h"

namespace semap::stream {

proto::Sim3 toProto(const Sim3& pose);

struct StreamPublisherOptions {  // not JSON: the worker makes it
  // Where keyframe previews go as files ({k}.jpg, {k}_segmentation.png); empty = nowhere.
  std::filesystem::path preview_dir;
  // Longest side of the preview sent over the stream; files keep the full size.
  int preview_size = 320;
  // Progress messages at most this often (the last one always goes).
  double status_interval_s = 0.25;
  map::ChunkCodecOptions codec;
  // A live session's: latencies from capture go into the status: "pose", "keyframe" (first
  // in the map, as a preview or final) and "fused" (its fused chunk in the map).
  const LiveClock* live_clock = nullptr;
};

class StreamPublisher : public pipeline::MapPublisher {
 public:
  using Sink = std::function<void(const proto::ServerMessage&)>;
  explicit StreamPublisher(Sink sink, StreamPublisherOptions options = {});

  void started(const ClassSet& classes) override { classes_ = classes; }
  void calibrated(const Calibration& calibration) override;
  void keyframeAdded(const pipeline::KeyframeChunkData& chunk) override;
  // A provisional chunk (its own labels, none to follow), replaced by the next revision.
  void keyframePreviewed(const pipeline::KeyframePreviewData& preview) override;
  void labelsUpdated(pipeline::LabelLayer layer, std::span<const uint32_t> labels,
                     std::span<const float> confidences) override;
  void posesUpdated(const std::vector<slam::KeyframePose>& poses) override;
  void mapReset() override;
  // A TrackedFrame per frame, and the status's tracking state and count.
  void frameTracked(const slam::FrameRecord& record) override;
  void frameDropped() override;
  uint64_t framesDropped() const;  // so far, in all

  // Frames read so far and in all (-1: unknown). Sends a status now and then.
  void progress(int frames_read, int frames_total);
  // Sends the status now, with `state` (and `error` when failed) and `warnings`.
  void finalStatus(proto::SessionStatus::State state, const std::string& error,
                   const std::vector<std::string>& warnings);
  // The status finalStatus() would send now (for a recording that must end with it).
  proto::ServerMessage statusMessage(proto::SessionStatus::State state, const std::string& error,
                                     const std::vector<std::string>& warnings) const;

 private:
  struct Chunk {
    uint64_t first = 0;
    size_t size = 0;
    std::vector<uint32_t> decoded_order;  // empty until the chunk is sent
    map::ChunkPoints points;              // until the chunk is sent
    Sim3 world_from_keyframe;
    double timestamp = 0;
    uint32_t revision = 0;
    std::string sent_labels[2], sent_confidences[2];  // by layer, decoded order
  };
  void sendHello(const PinholeCamera& camera);  // once, before the first chunk
  static proto::ServerMessage chunkMessage(int keyframe, uint32_t revision,
                                           const Sim3& world_from_keyframe, std::string draco,
                                           size_t points, double timestamp);
  // A keyframe's chunk went out: its latencies, with a live clock.
  void keyframeShown(int keyframe, double timestamp, bool fused);
  void sendChunk(int keyframe, Chunk& chunk, std::span<const uint32_t> labels,
                 std::span<const float> confidences);
  void sendPreview(const pipeline::KeyframeChunkData& chunk);
  void sendStatus(proto::SessionStatus::State state, const std::string& error,
                  const std::vector<std::string>& warnings);
  void send(const proto::ServerMessage& message);  // the sink, one call at a time

  Sink sink_;
  std::mutex sink_mutex_;  // held only around a sink call
  ClassSet classes_;
  StreamPublisherOptions options_;
  std::map<int, Chunk> chunks_;        // by keyframe id; the semantic thread's
  std::map<int, uint32_t> revisions_;  // by keyframe id: its last chunk's; the semantic thread's
  bool hello_sent_ = false;

  mutable std::mutex mutex_;                                      // the status counters below
  int frames_read_ = 0, frames_total_ = -1, frames_tracked_ = 0;  // tracked: with a pose
  uint64_t frames_dropped_ = 0;
  std::vector<bool> posed_;  // by frame index: tracked with a pose (frames_tracked_ counts them)
  std::string tracking_;
  std::string calibration_;                                         // Calibration::source
  LatencySamples pose_latency_, keyframe_latency_, fused_latency_;  // with a live clock
  std::set<int> shown_;  // keyframes in keyframe_latency_
  uint64_t points_ = 0;
  size_t keyframes_ = 0;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_status_{};
};

}  // namespace semap::stream

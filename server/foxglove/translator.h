// A session's stream (proto::ServerMessage, as the viewer gets it) in Foxglove's schemas
// (docs/architecture.md §9), for the live endpoint and map.mcap alike:
//   - each keyframe chunk: a foxglove.PointCloud in the keyframe's frame (channels.h's
//     layout), sent again when its labels or its scale change;
//   - keyframe poses and the camera (the stream's newest camera pose, else its newest
//     keyframe's): foxglove.FrameTransforms from "world" (a pose-graph correction moves a
//     keyframe's frame, and its points with it);
//   - the keyframe path and the camera's frustum: a foxglove.SceneUpdate;
//   - each keyframe's preview and segmentation: foxglove.CompressedImage;
//   - progress and the class list: JSON.
// It keeps each channel's latest messages, so that a late subscriber starts from the current
// map. Not thread-safe: one per connection or recording.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/transform.h"
#include "foxglove/channels.h"
#include "map/draco_chunk.h"
#include "semap.pb.h"

namespace semap::foxglove {

struct Message {
  Channel channel;
  uint64_t time_ns;     // when it was made: its log time, and the time inside it
  std::string payload;  // serialised protobuf, or JSON for the status
  uint32_t key = 0;     // the keyframe of a cloud: a newer message of the same channel and key
                        // supersedes it
};

class Translator {
 public:
  // The messages `message` makes, stamped `time_ns`. A chunk that does not decode, or labels
  // that do not fit their chunk, throw std::runtime_error (a stream out of order is a bug).
  std::vector<Message> translate(const proto::ServerMessage& message, uint64_t time_ns);
  // Each channel's latest state: the status, every frame's transform, every chunk's cloud,
  // the scene and the newest images.
  std::vector<Message> current() const;

 private:
  struct Chunk {
    uint32_t revision = 0;
    map::ChunkPoints points;
    std::vector<uint8_t> crf_label;  // kNoLabel until the CRF's labels arrive
    Sim3 world_from_keyframe;
    double sent_scale = 0;  // the scale applied to the cloud last sent
    Message cloud;
  };
  Message cloudOf(uint32_t id, Chunk& chunk, uint64_t time_ns) const;
  std::optional<Sim3> cameraPose() const;
  Message transforms(uint64_t time_ns) const;
  Message scene(uint64_t time_ns) const;
  Message status(uint64_t time_ns) const;
  void onChunk(const proto::KeyframeChunk& chunk, uint64_t time_ns, std::vector<Message>& out);
  void onLabels(const proto::LabelUpdate& labels, uint64_t time_ns, std::vector<Message>& out);
  void onPoses(const proto::PoseUpdate& poses, uint64_t time_ns, std::vector<Message>& out);
  void onPreview(const proto::FramePreview& preview, uint64_t time_ns, std::vector<Message>& out);
  void onTracked(const proto::TrackedFrame& tracked, uint64_t time_ns, std::vector<Message>& out);

  proto::Hello hello_;
  proto::SessionStatus status_;
  std::map<uint32_t, Chunk> chunks_;
  std::optional<Sim3> world_from_camera_;
  std::optional<Message> status_message_, transforms_, scene_, image_, segmentation_;
};

}  // namespace semap::foxglove

// The channels semap offers Foxglove (docs/architecture.md §9): the same six on the live
// endpoint (foxglove.websocket.v1) and in map.mcap, each with its topic, message encoding and
// schema as the Foxglove conventions name them, so that Foxglove's panels recognise them.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace semap::foxglove {

enum class Channel : uint8_t { kMap, kTransforms, kScene, kImage, kSegmentation, kStatus };
inline constexpr size_t kChannelCount = 6;

struct ChannelInfo {
  Channel channel;
  std::string_view topic;
  std::string_view encoding;         // of the messages: "protobuf" or "json"
  std::string_view schema_name;      // e.g. "foxglove.PointCloud"
  std::string_view schema_encoding;  // "protobuf" (a FileDescriptorSet) or "jsonschema"
};

// Every channel, in Channel's order.
const std::array<ChannelInfo, kChannelCount>& channels();
const ChannelInfo& channelInfo(Channel channel);
// The channel's schema: a serialised google.protobuf.FileDescriptorSet holding the message's
// file and every file it imports, or the JSON Schema of the status channel.
const std::string& schemaOf(Channel channel);

// Frame ids of the transform tree: the map's root, each keyframe and the live camera.
inline constexpr std::string_view kWorldFrame = "world";
inline constexpr std::string_view kCameraFrame = "camera";
std::string keyframeFrame(uint32_t keyframe_id);  // "keyframe_7"

// The per-point layout of the map's PointCloud messages: x y z (float32, metres in the
// keyframe's frame, its Sim3 scale applied), confidence of the fused label (float32, 0-1),
// red green blue (uint8), the fused label and the CRF's (uint8 class indices; kNoLabel where
// the CRF has not run yet) and dynamic (uint8, 1 for a point seen moving).
struct PointLayout {
  static constexpr uint32_t kX = 0, kY = 4, kZ = 8, kConfidence = 12, kRed = 16, kGreen = 17,
                            kBlue = 18, kLabel = 19, kCrfLabel = 20, kDynamic = 21, kStride = 24;
};
inline constexpr uint8_t kNoLabel = 255;

}  // namespace semap::foxglove

#include "foxglove/channels.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <functional>
#include <set>

#include "foxglove/CompressedImage.pb.h"
#include "foxglove/FrameTransforms.pb.h"
#include "foxglove/PointCloud.pb.h"
#include "foxglove/SceneUpdate.pb.h"

namespace semap::foxglove {
namespace {

namespace pb = google::protobuf;

// A message's file with its imports, dependencies first (the order a FileDescriptorSet's
// readers expect).
std::string descriptorSetOf(const pb::Descriptor* message) {
  pb::FileDescriptorSet set;
  std::set<std::string> added;
  std::function<void(const pb::FileDescriptor*)> add = [&](const pb::FileDescriptor* file) {
    if (!added.insert(file->name()).second) return;
    for (int i = 0; i < file->dependency_count(); ++i) add(file->dependency(i));
    file->CopyTo(set.add_file());
  };
  add(message->file());
  return set.SerializeAsString();
}

// What a status message holds (foxglove/translator.cpp writes it).
constexpr std::string_view kStatusSchema = R"({
  "title": "semap.Status",
  "description": "A mapping session's progress, and the classes its labels index",
  "type": "object",
  "properties": {
    "session_id": {"type": "string"},
    "state": {"type": "string", "enum": ["queued", "running", "done", "failed", "interrupted"]},
    "frames_read": {"type": "integer"},
    "frames_total": {"type": "integer", "description": "0 when unknown"},
    "frames_tracked": {"type": "integer"},
    "keyframes": {"type": "integer"},
    "points": {"type": "integer"},
    "tracking": {"type": "string"},
    "calibration": {"type": "string", "description": "the camera mapped with, in words"},
    "error": {"type": "string"},
    "warnings": {"type": "array", "items": {"type": "string"}},
    "class_set": {"type": "string"},
    "classes": {"type": "array", "items": {"type": "object", "properties": {
      "name": {"type": "string"}, "color": {"type": "string", "description": "#rrggbb"}}}}
  }
})";

}  // namespace

const std::array<ChannelInfo, kChannelCount>& channels() {
  static const std::array<ChannelInfo, kChannelCount> all{{
      {Channel::kMap, "/semap/map", "protobuf", "foxglove.PointCloud", "protobuf"},
      {Channel::kTransforms, "/tf", "protobuf", "foxglove.FrameTransforms", "protobuf"},
      {Channel::kScene, "/semap/scene", "protobuf", "foxglove.SceneUpdate", "protobuf"},
      {Channel::kImage, "/semap/keyframe/image", "protobuf", "foxglove.CompressedImage",
       "protobuf"},
      {Channel::kSegmentation, "/semap/keyframe/segmentation", "protobuf",
       "foxglove.CompressedImage", "protobuf"},
      {Channel::kStatus, "/semap/status", "json", "semap.Status", "jsonschema"},
  }};
  return all;
}

const ChannelInfo& channelInfo(Channel channel) { return channels()[static_cast<size_t>(channel)]; }

const std::string& schemaOf(Channel channel) {
  static const std::array<std::string, kChannelCount> schemas{
      descriptorSetOf(::foxglove::PointCloud::descriptor()),
      descriptorSetOf(::foxglove::FrameTransforms::descriptor()),
      descriptorSetOf(::foxglove::SceneUpdate::descriptor()),
      descriptorSetOf(::foxglove::CompressedImage::descriptor()),
      descriptorSetOf(::foxglove::CompressedImage::descriptor()),
      std::string(kStatusSchema),
  };
  return schemas[static_cast<size_t>(channel)];
}

std::string keyframeFrame(uint32_t keyframe_id) {
  return "keyframe_" + std::to_string(keyframe_id);
}

}  // namespace semap::foxglove

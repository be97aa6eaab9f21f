// Named GENERIC attributes in Draco point clouds (docs/notes/dependencies.md: attribute metadata
// with a "name" entry), shared by the map's file export and the stream's chunks. Internal to map/.
#pragma once

#include <draco/point_cloud/point_cloud.h>
#include <draco/point_cloud/point_cloud_builder.h>

#include <memory>
#include <string>

namespace semap::map::draco_attributes {

inline void name(draco::PointCloudBuilder& builder, int id, const std::string& name) {
  auto metadata = std::make_unique<draco::AttributeMetadata>();
  metadata->AddEntryString("name", name);
  builder.AddAttributeMetadata(id, std::move(metadata));
}

// The attribute named `name`, or nullptr.
inline const draco::PointAttribute* find(const draco::PointCloud& cloud, const std::string& name) {
  const draco::GeometryMetadata* metadata = cloud.GetMetadata();
  if (metadata == nullptr) return nullptr;
  const draco::AttributeMetadata* a = metadata->GetAttributeMetadataByStringEntry("name", name);
  return a == nullptr ? nullptr : cloud.GetAttributeByUniqueId(a->att_unique_id());
}

}  // namespace semap::map::draco_attributes

#include "map/draco_export.h"

#include <draco/compression/encode.h>
#include <draco/point_cloud/point_cloud_builder.h>

#include <memory>
#include <stdexcept>

#include "core/atomic_file.h"
#include "map/draco_attributes.h"

namespace semap::map {

std::vector<char> encodeDraco(const LabelledCloud& c, const ClassSet& classes,
                              const DracoOptions& o) {
  const size_t n = c.size();
  if (c.rgb.size() != n || c.label.size() != n || c.crf_label.size() != n ||
      c.confidence.size() != n || c.crf_confidence.size() != n || c.dynamic.size() != n)
    throw std::invalid_argument("draco: the cloud's attributes differ in length");
  // Draco 1.5 crashes quantising an empty cloud, and cannot decode one encoded unquantised.
  if (n == 0) throw std::invalid_argument("draco: an empty point cloud has no Draco encoding");
  if (o.position_bits < 1 || o.position_bits > 30 || o.speed < 0 || o.speed > 10)
    throw std::invalid_argument("draco: position_bits must be in [1, 30] and speed in [0, 10]");
  draco::PointCloudBuilder builder;
  builder.Start(static_cast<draco::PointIndex::ValueType>(n));
  const int position =
      builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  const int colour = builder.AddAttribute(draco::GeometryAttribute::COLOR, 3, draco::DT_UINT8);
  const int label = builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8);
  const int confidence =
      builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_FLOAT32);
  const int crf_label = builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8);
  const int crf_confidence =
      builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_FLOAT32);
  const int dynamic = builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8);
  if (n > 0) {
    builder.SetAttributeValuesForAllPoints(position, c.position.data(), sizeof(Eigen::Vector3f));
    builder.SetAttributeValuesForAllPoints(colour, c.rgb.data(), 3);
    builder.SetAttributeValuesForAllPoints(label, c.label.data(), 1);
    builder.SetAttributeValuesForAllPoints(confidence, c.confidence.data(), 4);
    builder.SetAttributeValuesForAllPoints(crf_label, c.crf_label.data(), 1);
    builder.SetAttributeValuesForAllPoints(crf_confidence, c.crf_confidence.data(), 4);
    builder.SetAttributeValuesForAllPoints(dynamic, c.dynamic.data(), 1);
  }
  draco_attributes::name(builder, label, "label");
  draco_attributes::name(builder, confidence, "confidence");
  draco_attributes::name(builder, crf_label, "crf_label");
  draco_attributes::name(builder, crf_confidence, "crf_confidence");
  draco_attributes::name(builder, dynamic, "dynamic");
  std::unique_ptr<draco::PointCloud> cloud = builder.Finalize(false);
  if (!cloud) throw std::runtime_error("draco: could not build the point cloud");
  // Into the metadata object the attribute metadata created: replacing it would drop them.
  std::string names;
  for (const auto& cls : classes.classes) names += (names.empty() ? "" : ",") + cls.name;
  cloud->metadata()->AddEntryString("class_set", classes.name);
  cloud->metadata()->AddEntryString("classes", names);

  draco::Encoder encoder;
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, o.position_bits);
  encoder.SetSpeedOptions(o.speed, o.speed);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodePointCloudToBuffer(*cloud, &buffer);
  if (!status.ok())
    throw std::runtime_error("draco: encoding failed: " + status.error_msg_string());
  return std::vector<char>(buffer.data(), buffer.data() + buffer.size());
}

void writeDraco(const std::filesystem::path& file, const LabelledCloud& cloud,
                const ClassSet& classes, const DracoOptions& options) {
  const std::vector<char> bytes = encodeDraco(cloud, classes, options);
  writeFileAtomically(file, std::string_view(bytes.data(), bytes.size()));
}

}  // namespace semap::map

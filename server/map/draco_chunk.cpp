#include "map/draco_chunk.h"

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/point_cloud/point_cloud_builder.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <unordered_map>

#include "map/draco_attributes.h"

namespace semap::map {
namespace {

// The quantisation grid, chosen here so that the encoder can compute every input point's cell.
struct Grid {
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  float range = 1;  // the largest extent of the points' box
  uint32_t max_cell = 1;

  // Draco's own quantisation, operation for operation in float (draco::Quantizer): an input
  // point's cell is the value Draco stores for it.
  Eigen::Vector3i cell(const Eigen::Vector3f& p) const {
    const float inverse_delta = static_cast<float>(max_cell) / range;
    Eigen::Vector3i c;
    for (int k = 0; k < 3; ++k) {
      const float value = (p[k] - origin[k]) * inverse_delta;
      c[k] = static_cast<int>(std::floor(value + 0.5f));
    }
    return c;
  }
  static uint64_t key(const Eigen::Vector3i& c) {
    // 21 bits per axis hold the 14-bit cells with room for a neighbour at -1.
    constexpr uint64_t mask = (1u << 21) - 1;
    return (static_cast<uint64_t>(c.x() + 1) & mask) |
           ((static_cast<uint64_t>(c.y() + 1) & mask) << 21) |
           ((static_cast<uint64_t>(c.z() + 1) & mask) << 42);
  }
};

Grid gridFor(const ChunkPoints& points, int bits) {
  Grid grid;
  grid.max_cell = (1u << bits) - 1;
  if (points.size() == 0) return grid;
  Eigen::Vector3f lo = points.position[0], hi = points.position[0];
  for (const Eigen::Vector3f& p : points.position) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  grid.origin = lo;
  const float extent = (hi - lo).maxCoeff();
  grid.range = extent > 0 ? extent : 1.0f;  // one point, or all at one place
  return grid;
}

// Matches decoded points to input points. Each decoded point is first matched within its own
// cell (where its input point is, Draco's quantisation being replicated) to a point of the same
// colour, label and dynamic flag; only the points left then look in the neighbouring cells (a
// value whose dequantised position rounds into the next cell), preferring the same attributes.
// Matching neighbours in the same
// pass let a point take another's input of the same attributes, and in large flat-coloured
// regions chains of such steals left a point with none. Each input point is used once.
std::vector<uint32_t> matchDecoded(const ChunkPoints& input, const ChunkPoints& decoded,
                                   const Grid& grid) {
  std::unordered_map<uint64_t, std::vector<uint32_t>> by_cell;
  by_cell.reserve(input.size());
  for (uint32_t i = 0; i < input.size(); ++i)
    by_cell[Grid::key(grid.cell(input.position[i]))].push_back(i);
  std::vector<bool> used(input.size(), false);
  constexpr uint32_t kNone = ~0u;
  std::vector<uint32_t> order(decoded.size(), kNone);
  const auto bestIn = [&](size_t d, const Eigen::Vector3i& cell, int* best_score) {
    int64_t best = -1;
    const auto it = by_cell.find(Grid::key(cell));
    if (it == by_cell.end()) return best;
    for (uint32_t i : it->second) {
      if (used[i]) continue;
      const int score = (input.rgb[i] == decoded.rgb[d]) + (input.label[i] == decoded.label[d]) +
                        (input.dynamic[i] == decoded.dynamic[d]);
      if (score > *best_score) best = i, *best_score = score;
      if (score == 3) break;
    }
    return best;
  };
  for (const bool neighbours : {false, true})
    for (size_t d = 0; d < decoded.size(); ++d) {
      if (order[d] != kNone) continue;
      const Eigen::Vector3i c = grid.cell(decoded.position[d]);
      int64_t best = -1;
      int best_score = -1;
      if (!neighbours) {
        best = bestIn(d, c, &best_score);
        if (best_score < 3) continue;  // perhaps another's: decided once the exact ones are
      } else {
        for (int dz = -1; dz <= 1 && best_score < 3; ++dz)
          for (int dy = -1; dy <= 1 && best_score < 3; ++dy)
            for (int dx = -1; dx <= 1 && best_score < 3; ++dx) {
              const int64_t i = bestIn(d, c + Eigen::Vector3i(dx, dy, dz), &best_score);
              if (i >= 0) best = i;
            }
        if (best < 0)
          throw std::runtime_error("draco chunk: a decoded point matches no input point");
      }
      if (best < 0) continue;
      used[static_cast<size_t>(best)] = true;
      order[d] = static_cast<uint32_t>(best);
    }
  return order;
}

}  // namespace

EncodedChunk encodeChunk(const ChunkPoints& p, const ChunkCodecOptions& o) {
  const size_t n = p.size();
  if (p.rgb.size() != n || p.label.size() != n || p.confidence.size() != n || p.dynamic.size() != n)
    throw std::invalid_argument("draco chunk: the attributes differ in length");
  if (o.position_bits < 1 || o.position_bits > 20 || o.speed < 0 || o.speed > 10)
    throw std::invalid_argument("draco chunk: position_bits must be in [1, 20], speed in [0, 10]");
  draco::PointCloudBuilder builder;
  builder.Start(static_cast<draco::PointIndex::ValueType>(n));
  const int position =
      builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  const int colour = builder.AddAttribute(draco::GeometryAttribute::COLOR, 3, draco::DT_UINT8);
  const int label = builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8);
  const int confidence =
      builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8);
  const int dynamic = builder.AddAttribute(draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8);
  if (n > 0) {
    builder.SetAttributeValuesForAllPoints(position, p.position.data(), sizeof(Eigen::Vector3f));
    builder.SetAttributeValuesForAllPoints(colour, p.rgb.data(), 3);
    builder.SetAttributeValuesForAllPoints(label, p.label.data(), 1);
    builder.SetAttributeValuesForAllPoints(confidence, p.confidence.data(), 1);
    builder.SetAttributeValuesForAllPoints(dynamic, p.dynamic.data(), 1);
  }
  draco_attributes::name(builder, label, "label");
  draco_attributes::name(builder, confidence, "confidence");
  draco_attributes::name(builder, dynamic, "dynamic");
  std::unique_ptr<draco::PointCloud> cloud = builder.Finalize(false);
  if (!cloud) throw std::runtime_error("draco chunk: could not build the point cloud");

  const Grid grid = gridFor(p, o.position_bits);
  draco::Encoder encoder;
  encoder.SetAttributeExplicitQuantization(draco::GeometryAttribute::POSITION, o.position_bits, 3,
                                           grid.origin.data(), grid.range);
  encoder.SetSpeedOptions(o.speed, o.speed);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodePointCloudToBuffer(*cloud, &buffer);
  if (!status.ok())
    throw std::runtime_error("draco chunk: encoding failed: " + status.error_msg_string());
  EncodedChunk out;
  out.bytes.assign(buffer.data(), buffer.size());
  if (!o.decoded_order) return out;
  const ChunkPoints decoded = decodeChunk(out.bytes);
  if (decoded.size() != n)
    throw std::runtime_error("draco chunk: " + std::to_string(decoded.size()) +
                             " points decoded of " + std::to_string(n));
  out.decoded_order = matchDecoded(p, decoded, grid);
  return out;
}

ChunkPoints decodeChunk(std::string_view bytes) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto result = decoder.DecodePointCloudFromBuffer(&buffer);
  if (!result.ok())
    throw std::runtime_error("draco chunk: cannot decode: " + result.status().error_msg_string());
  const draco::PointCloud& cloud = *result.value();
  const draco::PointAttribute* position =
      cloud.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  const draco::PointAttribute* colour = cloud.GetNamedAttribute(draco::GeometryAttribute::COLOR);
  const draco::PointAttribute* label = draco_attributes::find(cloud, "label");
  const draco::PointAttribute* confidence = draco_attributes::find(cloud, "confidence");
  const draco::PointAttribute* dynamic = draco_attributes::find(cloud, "dynamic");
  if (position == nullptr || colour == nullptr || label == nullptr || confidence == nullptr ||
      dynamic == nullptr)
    throw std::runtime_error("draco chunk: position, colour, label, confidence or dynamic missing");
  ChunkPoints out;
  const size_t n = cloud.num_points();
  out.position.resize(n), out.rgb.resize(n), out.label.resize(n), out.confidence.resize(n);
  out.dynamic.resize(n);
  for (draco::PointIndex i(0); i < cloud.num_points(); ++i) {
    const size_t k = i.value();
    position->GetMappedValue(i, out.position[k].data());
    colour->GetMappedValue(i, out.rgb[k].data());
    label->GetMappedValue(i, &out.label[k]);
    confidence->GetMappedValue(i, &out.confidence[k]);
    dynamic->GetMappedValue(i, &out.dynamic[k]);
  }
  return out;
}

}  // namespace semap::map

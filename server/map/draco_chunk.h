// A keyframe's points as one Draco message of the live stream (docs/architecture.md §9): POSITION
// (float x 3, quantised to a grid this codec chooses), COLOR (uint8 x 3) and three GENERIC
// uint8 attributes named by attribute metadata: "label", "confidence" (confidence x 255) and
// "dynamic" (1 for a point seen moving, pipeline/mapping_session.h; else 0).
//
// Draco's kd-tree encoder reorders points, and label updates must name points in the order a
// client decodes them. The encoder therefore decodes its own output and matches every decoded
// point to its input point (by quantised position, then colour and label), returning the
// decoded order; a label update lists labels in that order.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace semap::map {

struct ChunkPoints {
  std::vector<Eigen::Vector3f> position;
  std::vector<std::array<uint8_t, 3>> rgb;
  std::vector<uint8_t> label;
  std::vector<uint8_t> confidence;  // x 255
  std::vector<uint8_t> dynamic;     // 1 = seen moving
  size_t size() const { return position.size(); }
};

struct EncodedChunk {
  std::string bytes;
  // decoded_order[d] = the input index of the d-th decoded point; a permutation.
  std::vector<uint32_t> decoded_order;  // empty without ChunkCodecOptions::decoded_order
};

struct ChunkCodecOptions {  // not JSON: the stream format, fixed
  // 14 bits keep a point within 1/16384 of its keyframe's extent (docs/architecture.md §12's
  // budget).
  int position_bits = 14;
  // Draco speed: 5 halves the encode time of 0-3 at ~1.6x the size (docs/notes/dependencies.md); a
  // chunk is encoded while the map grows, so time matters more than the last byte.
  int speed = 5;
  // Decode the chunk again to find each decoded point's input point (EncodedChunk's
  // decoded_order, which LabelUpdates need); a chunk no update refers to skips that cost.
  bool decoded_order = true;
};

// Throws std::invalid_argument for attributes of different lengths, std::runtime_error when
// Draco fails.
EncodedChunk encodeChunk(const ChunkPoints& points, const ChunkCodecOptions& options = {});
// Throws std::runtime_error for bytes that are not such a chunk.
ChunkPoints decodeChunk(std::string_view bytes);

// `values` (input order) put in decoded order.
template <typename T>
std::vector<T> inDecodedOrder(std::span<const T> values, std::span<const uint32_t> order) {
  std::vector<T> out(order.size());
  for (size_t d = 0; d < order.size(); ++d) out[d] = values[order[d]];
  return out;
}

}  // namespace semap::map

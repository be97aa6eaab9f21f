// Keyframe chunks of the stream: Draco reorders points, and the encoder must know the order
// a client decodes them in, or every later label update paints the wrong points.
#include "map/draco_chunk.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

namespace semap::map {
namespace {

ChunkPoints randomChunk(size_t n, uint32_t seed, int duplicates) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> coordinate(-2.0f, 2.0f), depth(1.0f, 6.0f);
  std::uniform_int_distribution<int> byte(0, 255), label(0, 12);
  ChunkPoints p;
  for (size_t i = 0; i < n; ++i) {
    p.position.emplace_back(coordinate(random), coordinate(random), depth(random));
    p.rgb.push_back({static_cast<uint8_t>(byte(random)), static_cast<uint8_t>(byte(random)),
                     static_cast<uint8_t>(byte(random))});
    p.label.push_back(static_cast<uint8_t>(label(random)));
    p.confidence.push_back(static_cast<uint8_t>(byte(random)));
    p.dynamic.push_back(byte(random) < 40 ? 1 : 0);
  }
  // Points in one quantisation cell: the matching must still use each input point once.
  for (int k = 0; k < duplicates; ++k) {
    const size_t a = static_cast<size_t>(k) * 7 % n, b = (static_cast<size_t>(k) * 13 + 1) % n;
    p.position[b] = p.position[a] + Eigen::Vector3f(1e-6f, 0, 0);
  }
  return p;
}

TEST(DracoChunk, DecodedOrderMapsEveryDecodedPointToItsInput) {
  const ChunkPoints input = randomChunk(20000, 1, 50);
  const EncodedChunk encoded = encodeChunk(input);
  const ChunkPoints decoded = decodeChunk(encoded.bytes);
  ASSERT_EQ(decoded.size(), input.size());
  ASSERT_EQ(encoded.decoded_order.size(), input.size());
  std::set<uint32_t> seen(encoded.decoded_order.begin(), encoded.decoded_order.end());
  EXPECT_EQ(seen.size(), input.size());  // a permutation
  size_t moved = 0, colour_mismatch = 0;
  // 14 bits over the 5 m extent of the box: a cell of 0.3 mm.
  const float cell = 5.0f / 16383.0f;
  for (size_t d = 0; d < decoded.size(); ++d) {
    const uint32_t i = encoded.decoded_order[d];
    moved += i != d;
    ASSERT_LE((decoded.position[d] - input.position[i]).cwiseAbs().maxCoeff(), cell) << d;
    colour_mismatch += decoded.rgb[d] != input.rgb[i] || decoded.label[d] != input.label[i] ||
                       decoded.confidence[d] != input.confidence[i] ||
                       decoded.dynamic[d] != input.dynamic[i];
  }
  EXPECT_GT(moved, input.size() / 2);  // Draco did reorder: the test means something
  EXPECT_EQ(colour_mismatch, 0u);
  const double bytes_per_point = static_cast<double>(encoded.bytes.size()) / input.size();
  std::cout << "chunk of " << input.size() << " random points: " << bytes_per_point
            << " bytes per point\n";
}

// A chunk no label update will refer to skips the matching: the same bytes, no order.
TEST(DracoChunk, WithoutTheDecodedOrderTheBytesAreTheSame) {
  const ChunkPoints input = randomChunk(5000, 2, 10);
  const EncodedChunk ordered = encodeChunk(input);
  const EncodedChunk unordered = encodeChunk(input, {.decoded_order = false});
  EXPECT_TRUE(unordered.decoded_order.empty());
  EXPECT_EQ(unordered.bytes, ordered.bytes);
}

// The road just in front of a 640x480 camera in a keyframe whose map spans metres: pixels a
// fraction of a quantisation cell apart, all of one colour and label. Each decoded point must
// still find its own input point (a greedy match across neighbouring cells once failed here).
TEST(DracoChunk, DenseFlatColouredPointsAllFindTheirInput) {
  ChunkPoints p;
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) {
      p.position.emplace_back(-0.08f + x * 1.5e-4f, -0.01f + y * 1.1e-4f, 0.14f + y * 2.3e-5f);
      p.rgb.push_back({90, 90, 90});
      p.label.push_back(3);
      p.confidence.push_back(200);
      p.dynamic.push_back(0);
    }
  p.position.emplace_back(5.0f, 2.0f, 10.0f);  // the map's far end: cells of 0.6 mm
  p.rgb.push_back({90, 90, 90}), p.label.push_back(3), p.confidence.push_back(200);
  p.dynamic.push_back(0);
  const EncodedChunk encoded = encodeChunk(p);
  const ChunkPoints decoded = decodeChunk(encoded.bytes);
  ASSERT_EQ(encoded.decoded_order.size(), p.size());
  const float cell = 10.2f / 16383;
  float worst = 0;
  for (size_t d = 0; d < decoded.size(); ++d)
    worst = std::max(
        worst, (decoded.position[d] - p.position[encoded.decoded_order[d]]).cwiseAbs().maxCoeff());
  EXPECT_LE(worst, 1.5f * cell);
}

TEST(DracoChunk, LabelsInDecodedOrderFollowThePoints) {
  const ChunkPoints input = randomChunk(3000, 2, 0);
  const EncodedChunk encoded = encodeChunk(input);
  std::vector<uint8_t> relabelled(input.size());
  for (size_t i = 0; i < input.size(); ++i) relabelled[i] = static_cast<uint8_t>(i % 251);
  const std::vector<uint8_t> sent = inDecodedOrder<uint8_t>(relabelled, encoded.decoded_order);
  const ChunkPoints decoded = decodeChunk(encoded.bytes);
  // The d-th decoded point is input point decoded_order[d]: its new label is at d.
  for (size_t d = 0; d < decoded.size(); ++d)
    ASSERT_EQ(sent[d], relabelled[encoded.decoded_order[d]]);
}

TEST(DracoChunk, EdgeCasesAndBadInput) {
  EXPECT_EQ(decodeChunk(encodeChunk({}).bytes).size(), 0u);
  ChunkPoints one = randomChunk(1, 3, 0);
  EXPECT_EQ(encodeChunk(one).decoded_order, std::vector<uint32_t>{0});
  ChunkPoints same = randomChunk(10, 4, 0);
  for (auto& p : same.position) p = same.position[0];  // all at one place
  EXPECT_EQ(decodeChunk(encodeChunk(same).bytes).size(), 10u);
  ChunkPoints broken = randomChunk(10, 5, 0);
  broken.label.pop_back();
  EXPECT_THROW(encodeChunk(broken), std::invalid_argument);
  EXPECT_THROW(decodeChunk("not draco at all"), std::runtime_error);
}

}  // namespace
}  // namespace semap::map

// MCAP files as the spec lays them out, read back record by record: magic at both ends, the
// header, schemas and channels before the chunks, each chunk (with a correct CRC) followed by
// its message indexes, the data end, and a summary whose offsets, chunk indexes and statistics
// agree with what was written. @mcap/core reads the same files in the Foxglove test.
#include "foxglove/mcap_writer.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "foxglove/PointCloud.pb.h"
#include "foxglove/mcap_recorder.h"
#include "map/draco_chunk.h"
#include "support/temp_dir.h"

namespace semap::foxglove {
namespace {

struct Record {
  uint8_t opcode;
  uint64_t offset;  // of the record in the file
  std::string body;
};

template <class T>
T read(std::string_view bytes, size_t at) {
  T value = 0;
  for (size_t i = 0; i < sizeof(T); ++i)
    value |= static_cast<T>(static_cast<uint8_t>(bytes[at + i])) << (8 * i);
  return value;
}

std::string fileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every record between the leading and trailing magic.
std::vector<Record> records(const std::string& file) {
  std::vector<Record> out;
  for (size_t at = 8; at + 9 <= file.size() - 8;) {
    const auto length = read<uint64_t>(file, at + 1);
    out.push_back({static_cast<uint8_t>(file[at]), at, file.substr(at + 9, length)});
    at += 9 + length;
  }
  return out;
}

TEST(McapWriter, WritesChunksIndexesAndASummaryThatAgree) {
  test::TempDir dir("mcap");
  const auto path = dir.path() / "test.mcap";
  {
    McapWriter w(path, {.chunk_bytes = 200});
    const uint16_t schema = w.addSchema("foxglove.PointCloud", "protobuf", "descriptor bytes");
    const uint16_t a = w.addChannel(schema, "/a", "protobuf");
    const uint16_t b = w.addChannel(schema, "/b", "protobuf");
    for (uint64_t i = 0; i < 20; ++i)
      w.write(i % 3 == 0 ? b : a, 1000 + i, 1000 + i, std::string(50, 'x'));
    EXPECT_EQ(w.messages(), 20u);
    w.close();
  }
  const std::string file = fileBytes(path);
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(file.size(), 16u);
  EXPECT_EQ(file.substr(0, 8), magic);
  EXPECT_EQ(file.substr(file.size() - 8), magic);
  const std::vector<Record> all = records(file);
  ASSERT_GE(all.size(), 6u);
  EXPECT_EQ(all[0].opcode, 0x01);  // header
  EXPECT_EQ(all[1].opcode, 0x03);  // schema
  EXPECT_EQ(all[2].opcode, 0x04);
  EXPECT_EQ(all[3].opcode, 0x04);
  EXPECT_EQ(all.back().opcode, 0x02);  // footer

  size_t chunks = 0, messages = 0, data_end = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    const Record& r = all[i];
    if (r.opcode == 0x0f) data_end = i;
    if (r.opcode != 0x06) continue;
    ++chunks;
    const auto size = read<uint64_t>(r.body, 16);
    const auto crc = read<uint32_t>(r.body, 24);
    const auto compression = read<uint32_t>(r.body, 28);
    EXPECT_EQ(compression, 0u);
    const auto length = read<uint64_t>(r.body, 32);
    ASSERT_EQ(length, size);
    const std::string inner = r.body.substr(40, length);
    EXPECT_EQ(crc32(inner), crc);
    for (size_t at = 0; at < inner.size(); at += 9 + read<uint64_t>(inner, at + 1)) {
      EXPECT_EQ(inner[at], 0x05);
      ++messages;
    }
    EXPECT_EQ(all[i + 1].opcode, 0x07);  // its message indexes follow it
  }
  EXPECT_GE(chunks, 4u);  // 200-byte chunks of 50-byte messages
  EXPECT_EQ(messages, 20u);
  ASSERT_GT(data_end, 0u);
  EXPECT_EQ(read<uint32_t>(all[data_end].body, 0), crc32(file.substr(0, all[data_end].offset)));

  // The footer points at the summary and its offsets; the statistics count what was written.
  const std::string& footer = all.back().body;
  const auto summary_start = read<uint64_t>(footer, 0);
  const auto offsets_start = read<uint64_t>(footer, 8);
  EXPECT_EQ(summary_start, all[data_end + 1].offset);
  size_t chunk_indexes = 0;
  for (const Record& r : all) {
    if (r.offset < summary_start) continue;
    if (r.opcode == 0x08) ++chunk_indexes;
    if (r.opcode == 0x0b) {
      EXPECT_EQ(read<uint64_t>(r.body, 0), 20u);      // messages
      EXPECT_EQ(read<uint16_t>(r.body, 8), 1u);       // schemas
      EXPECT_EQ(read<uint32_t>(r.body, 10), 2u);      // channels
      EXPECT_EQ(read<uint32_t>(r.body, 22), chunks);  // chunks
      EXPECT_EQ(read<uint64_t>(r.body, 26), 1000u);   // first log time
      EXPECT_EQ(read<uint64_t>(r.body, 34), 1019u);   // last
    }
    if (r.opcode == 0x0e) {
      EXPECT_GE(r.offset, offsets_start);
      const auto group_start = read<uint64_t>(r.body, 1);
      const auto it = std::find_if(all.begin(), all.end(),
                                   [&](const Record& x) { return x.offset == group_start; });
      ASSERT_NE(it, all.end());
      EXPECT_EQ(it->opcode, static_cast<uint8_t>(r.body[0]));
    }
  }
  EXPECT_EQ(chunk_indexes, chunks);
  const auto footer_crc = read<uint32_t>(footer, 16);
  EXPECT_EQ(footer_crc,
            crc32(file.substr(summary_start, all.back().offset + 9 + 16 - summary_start)));
}

TEST(McapWriter, Crc32IsZlibs) {
  EXPECT_EQ(crc32("123456789"), 0xcbf43926u);
  EXPECT_EQ(crc32("56789", crc32("1234")), 0xcbf43926u);
  EXPECT_EQ(crc32(""), 0u);
}

TEST(McapWriter, RefusesAPathItCannotWriteAndAChannelItDoesNotHave) {
  EXPECT_THROW(McapWriter("/nonexistent/dir/x.mcap"), std::runtime_error);
  test::TempDir dir("mcap-bad");
  McapWriter w(dir.path() / "x.mcap");
  EXPECT_THROW(w.write(0, 1, 1, "data"), std::invalid_argument);
}

// The messages of a recording, from its chunks: (channel id, log time, data).
std::vector<std::tuple<uint16_t, uint64_t, std::string>> messagesOf(const std::string& file) {
  std::vector<std::tuple<uint16_t, uint64_t, std::string>> out;
  for (const Record& r : records(file)) {
    if (r.opcode != 0x06) continue;
    const std::string inner = r.body.substr(40, read<uint64_t>(r.body, 32));
    for (size_t at = 0; at < inner.size();) {
      const auto length = read<uint64_t>(inner, at + 1);
      const std::string body = inner.substr(at + 9, length);
      out.emplace_back(read<uint16_t>(body, 0), read<uint64_t>(body, 6), body.substr(22));
      at += 9 + length;
    }
  }
  return out;
}

TEST(McapRecorder, WritesAKeyframesCloudAtMostOncePerIntervalAndItsLastOneAtTheEnd) {
  test::TempDir dir("mcap-recorder");
  map::ChunkPoints points;
  for (int i = 0; i < 40; ++i) {
    points.position.emplace_back(0.1f * i, 0, 1);
    points.rgb.push_back({1, 2, 3});
    points.label.push_back(0);
    points.confidence.push_back(0);
    points.dynamic.push_back(0);
  }
  proto::ServerMessage chunk;
  chunk.mutable_chunk()->set_keyframe_id(4);
  chunk.mutable_chunk()->set_revision(1);
  chunk.mutable_chunk()->mutable_world_from_keyframe()->set_qw(1);
  chunk.mutable_chunk()->mutable_world_from_keyframe()->set_scale(1);
  chunk.mutable_chunk()->set_draco(map::encodeChunk(points).bytes);
  const auto labels = [](uint8_t label) {
    proto::ServerMessage m;
    m.mutable_labels()->set_keyframe_id(4);
    m.mutable_labels()->set_revision(1);
    m.mutable_labels()->set_layer(proto::LabelUpdate::FUSED);
    m.mutable_labels()->set_labels(std::string(40, static_cast<char>(label)));
    return m;
  };
  const uint64_t s = 1000000000;
  {
    McapRecorder recorder(dir.path() / "r.mcap", {.cloud_interval_s = 1.0});
    recorder.record(chunk, 10 * s);  // written: the keyframe's first cloud
    for (uint8_t k = 1; k <= 8; ++k) recorder.record(labels(k), 10 * s + k * s / 10);  // wait
    recorder.record(labels(9), 11 * s + s / 2);       // due: written, the latest labels
    recorder.record(labels(10), 11 * s + s / 2 + 1);  // waits until close
    recorder.close();
  }
  std::vector<std::pair<uint64_t, int>> clouds;  // log time, first point's label
  uint64_t previous = 0;
  for (const auto& [channel, time, data] : messagesOf(fileBytes(dir.path() / "r.mcap"))) {
    EXPECT_GE(time, previous);
    previous = time;
    if (channel != 0) continue;  // the map's channel is the first
    ::foxglove::PointCloud cloud;
    ASSERT_TRUE(cloud.ParseFromString(data));
    EXPECT_EQ(static_cast<uint64_t>(cloud.timestamp().seconds()) * s + cloud.timestamp().nanos(),
              time);
    clouds.emplace_back(time, static_cast<uint8_t>(cloud.data()[PointLayout::kLabel]));
  }
  ASSERT_EQ(clouds.size(), 3u);
  EXPECT_EQ(clouds[0], std::make_pair(10 * s, 0));
  EXPECT_EQ(clouds[1], std::make_pair(11 * s + s / 2, 9));
  EXPECT_EQ(clouds[2], std::make_pair(11 * s + s / 2 + 1, 10));
}

}  // namespace
}  // namespace semap::foxglove

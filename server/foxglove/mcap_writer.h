// A writer of MCAP files (https://mcap.dev/spec), the recording format Foxglove and ROS 2 read:
// schemas and channels, then messages in uncompressed chunks, each followed by its message
// indexes, and a summary (schemas, channels, chunk indexes, statistics, summary offsets) that
// lets a reader seek by time. CRCs are written for the chunks, the data section and the
// summary. Debian has no MCAP library, hence this small one; @mcap/core (npm) checks its output
// in tests/integration/foxglove_test.mjs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace semap::foxglove {

struct McapWriterOptions {        // not JSON: set by the recorder
  size_t chunk_bytes = 4u << 20;  // a chunk is closed once its messages pass this size
  std::string profile;            // "" or a well-known profile such as "ros2"
};

class McapWriter {
 public:
  // Starts the file (magic and header). Throws std::runtime_error if it cannot be written.
  explicit McapWriter(const std::filesystem::path& path, McapWriterOptions options = {});
  ~McapWriter();  // closes the file if close() was not called, without throwing
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  uint16_t addSchema(std::string_view name, std::string_view encoding, std::string_view data);
  uint16_t addChannel(uint16_t schema_id, std::string_view topic,
                      std::string_view message_encoding);
  // Messages may come in any time order; each chunk records its own time range.
  void write(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
             std::string_view data);
  // The last chunk, the summary and the footer. Throws std::runtime_error on a write error.
  void close();

  uint64_t messages() const { return message_count_; }

 private:
  struct ChunkIndex {
    uint64_t start_time, end_time, offset, length;
    std::map<uint16_t, uint64_t> message_index_offsets;
    uint64_t message_index_length, size;
  };
  void writeRecord(uint8_t opcode, std::string_view body);
  void flushChunk();

  std::filesystem::path path_;
  McapWriterOptions options_;
  std::ofstream out_;
  uint64_t offset_ = 0;    // bytes written so far
  uint32_t data_crc_ = 0;  // running CRC-32 of everything written, up to the data end
  bool closed_ = false;
  std::vector<std::string> schemas_, channels_;  // their records' bodies, for the summary
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint64_t message_count_ = 0, start_time_ = UINT64_MAX, end_time_ = 0;
  // The open chunk: its records, time range and each channel's (log time, offset) entries.
  std::string chunk_;
  uint64_t chunk_start_ = UINT64_MAX, chunk_end_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_entries_;
  uint32_t sequence_ = 0;
};

// CRC-32 (IEEE 802.3, as zlib computes it) of `bytes`, continuing from `crc`.
uint32_t crc32(std::string_view bytes, uint32_t crc = 0);

}  // namespace semap::foxglove

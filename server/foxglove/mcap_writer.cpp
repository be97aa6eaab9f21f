#include "foxglove/mcap_writer.h"

#include <array>
#include <stdexcept>

#include "core/log.h"

namespace semap::foxglove {
namespace {

constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};
enum Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0b,
  kSummaryOffset = 0x0e,
  kDataEnd = 0x0f,
};

// Little-endian fields, as MCAP writes every integer.
template <class T>
void put(std::string& out, T value) {
  for (size_t i = 0; i < sizeof(T); ++i) out += static_cast<char>((value >> (8 * i)) & 0xff);
}
void putString(std::string& out, std::string_view s) {
  put<uint32_t>(out, static_cast<uint32_t>(s.size()));
  out.append(s);
}
std::string record(uint8_t opcode, std::string_view body) {
  std::string r;
  put<uint8_t>(r, opcode);
  put<uint64_t>(r, body.size());
  r.append(body);
  return r;
}

const std::array<uint32_t, 256>& crcTable() {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}

}  // namespace

uint32_t crc32(std::string_view bytes, uint32_t crc) {
  crc = ~crc;
  for (const char b : bytes) crc = crcTable()[(crc ^ static_cast<uint8_t>(b)) & 0xff] ^ (crc >> 8);
  return ~crc;
}

McapWriter::McapWriter(const std::filesystem::path& path, McapWriterOptions options)
    : path_(path), options_(std::move(options)), out_(path, std::ios::binary | std::ios::trunc) {
  if (!out_) throw std::runtime_error("cannot write " + path.string());
  out_.write(kMagic.data(), kMagic.size());
  offset_ = kMagic.size();
  data_crc_ = crc32(kMagic);
  std::string header;
  putString(header, options_.profile);
  putString(header, "semap");
  writeRecord(kHeader, header);
}

McapWriter::~McapWriter() {
  if (closed_) return;
  try {
    close();
  } catch (const std::exception& e) {
    log::warn("mcap", e.what());
  }
}

void McapWriter::writeRecord(uint8_t opcode, std::string_view body) {
  const std::string r = record(opcode, body);
  out_.write(r.data(), static_cast<std::streamsize>(r.size()));
  offset_ += r.size();
  data_crc_ = crc32(r, data_crc_);
}

uint16_t McapWriter::addSchema(std::string_view name, std::string_view encoding,
                               std::string_view data) {
  const auto id = static_cast<uint16_t>(schemas_.size() + 1);  // 0 means "no schema"
  std::string body;
  put<uint16_t>(body, id);
  putString(body, name);
  putString(body, encoding);
  putString(body, data);
  writeRecord(kSchema, body);
  schemas_.push_back(std::move(body));
  return id;
}

uint16_t McapWriter::addChannel(uint16_t schema_id, std::string_view topic,
                                std::string_view message_encoding) {
  const auto id = static_cast<uint16_t>(channels_.size());
  std::string body;
  put<uint16_t>(body, id);
  put<uint16_t>(body, schema_id);
  putString(body, topic);
  putString(body, message_encoding);
  put<uint32_t>(body, 0);  // no metadata
  writeRecord(kChannel, body);
  channels_.push_back(std::move(body));
  channel_counts_[id] = 0;
  return id;
}

void McapWriter::write(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
                       std::string_view data) {
  if (channel_id >= channels_.size())
    throw std::invalid_argument("mcap: no channel " + std::to_string(channel_id));
  std::string body;
  put<uint16_t>(body, channel_id);
  put<uint32_t>(body, sequence_++);
  put<uint64_t>(body, log_time_ns);
  put<uint64_t>(body, publish_time_ns);
  body.append(data);
  chunk_index_entries_[channel_id].emplace_back(log_time_ns, chunk_.size());
  chunk_ += record(kMessage, body);
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  start_time_ = std::min(start_time_, log_time_ns);
  end_time_ = std::max(end_time_, log_time_ns);
  ++channel_counts_[channel_id];
  ++message_count_;
  if (chunk_.size() >= options_.chunk_bytes) flushChunk();
}

void McapWriter::flushChunk() {
  if (chunk_.empty()) return;
  ChunkIndex index{.start_time = chunk_start_, .end_time = chunk_end_, .offset = offset_};
  std::string body;
  put<uint64_t>(body, chunk_start_);
  put<uint64_t>(body, chunk_end_);
  put<uint64_t>(body, chunk_.size());
  put<uint32_t>(body, crc32(chunk_));
  putString(body, "");  // uncompressed
  put<uint64_t>(body, chunk_.size());
  body += chunk_;
  writeRecord(kChunk, body);
  index.length = offset_ - index.offset;
  index.size = chunk_.size();
  const uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_entries_) {
    index.message_index_offsets[channel] = offset_;
    std::string m;
    put<uint16_t>(m, channel);
    put<uint32_t>(m, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      put<uint64_t>(m, time);
      put<uint64_t>(m, at);
    }
    writeRecord(kMessageIndex, m);
  }
  index.message_index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_entries_.clear();
  chunk_start_ = UINT64_MAX;
  chunk_end_ = 0;
}

void McapWriter::close() {
  if (closed_) return;
  closed_ = true;
  flushChunk();
  std::string data_end;
  put<uint32_t>(data_end, data_crc_);
  writeRecord(kDataEnd, data_end);

  // The summary: one group of records per opcode, then where each group starts.
  const uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::tuple<uint8_t, uint64_t, uint64_t>> groups;
  const auto group = [&](uint8_t opcode, const std::vector<std::string>& bodies) {
    if (bodies.empty()) return;
    const uint64_t start = summary_start + summary.size();
    for (const std::string& b : bodies) summary += record(opcode, b);
    groups.emplace_back(opcode, start, summary_start + summary.size() - start);
  };
  group(kSchema, schemas_);
  group(kChannel, channels_);
  std::vector<std::string> indexes;
  for (const ChunkIndex& c : chunk_indexes_) {
    std::string b;
    put<uint64_t>(b, c.start_time);
    put<uint64_t>(b, c.end_time);
    put<uint64_t>(b, c.offset);
    put<uint64_t>(b, c.length);
    put<uint32_t>(b, static_cast<uint32_t>(c.message_index_offsets.size() * 10));
    for (const auto& [channel, at] : c.message_index_offsets) {
      put<uint16_t>(b, channel);
      put<uint64_t>(b, at);
    }
    put<uint64_t>(b, c.message_index_length);
    putString(b, "");
    put<uint64_t>(b, c.size);  // compressed: the same, uncompressed
    put<uint64_t>(b, c.size);
    indexes.push_back(std::move(b));
  }
  group(kChunkIndex, indexes);
  std::string stats;
  put<uint64_t>(stats, message_count_);
  put<uint16_t>(stats, static_cast<uint16_t>(schemas_.size()));
  put<uint32_t>(stats, static_cast<uint32_t>(channels_.size()));
  put<uint32_t>(stats, 0);  // attachments
  put<uint32_t>(stats, 0);  // metadata
  put<uint32_t>(stats, static_cast<uint32_t>(chunk_indexes_.size()));
  put<uint64_t>(stats, message_count_ ? start_time_ : 0);
  put<uint64_t>(stats, message_count_ ? end_time_ : 0);
  put<uint32_t>(stats, static_cast<uint32_t>(channel_counts_.size() * 10));
  for (const auto& [channel, count] : channel_counts_) {
    put<uint16_t>(stats, channel);
    put<uint64_t>(stats, count);
  }
  group(kStatistics, {stats});
  const uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& [opcode, start, length] : groups) {
    std::string b;
    put<uint8_t>(b, opcode);
    put<uint64_t>(b, start);
    put<uint64_t>(b, length);
    summary += record(kSummaryOffset, b);
  }
  // The footer's CRC covers the summary and the footer up to the CRC itself.
  std::string footer;
  put<uint8_t>(footer, kFooter);
  put<uint64_t>(footer, 8 + 8 + 4);
  put<uint64_t>(footer, summary_start);
  put<uint64_t>(footer, summary_offset_start);
  put<uint32_t>(footer, crc32(footer, crc32(summary)));
  summary += footer;
  summary.append(kMagic);
  out_.write(summary.data(), static_cast<std::streamsize>(summary.size()));
  out_.close();
  if (!out_) throw std::runtime_error("mcap: cannot finish " + path_.string());
}

}  // namespace semap::foxglove

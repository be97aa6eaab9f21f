#include "core/png_decoder.h"

#include <libdeflate.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <string_view>
#include <vector>

namespace semap {
namespace {

constexpr std::array<uint8_t, 8> kSignature = {137, 80, 78, 71, 13, 10, 26, 10};
// OpenCV's own limit (CV_IO_MAX_IMAGE_PIXELS); beyond, its answer is the one to give.
constexpr uint64_t kMaxPixels = uint64_t{1} << 30;
// Deflate turns a byte into at most 1032 (258 bytes from two bits): a header promising more
// than that of its data is damaged, and is not worth allocating for.
constexpr uint64_t kMaxInflation = 1032;
// The largest scanline buffer a thread keeps for its next image (a 4096 x 4096 RGBA image).
constexpr uint64_t kMaxKeptScanlines = uint64_t{64} << 20;

uint32_t bigEndian(const uint8_t* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}

bool isChunkType(const uint8_t* type) {
  return std::all_of(type, type + 4,
                     [](uint8_t c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); });
}

struct Header {
  uint32_t width = 0, height = 0;
  int channels = 0;  // 1 grey, 2 grey and alpha, 3 RGB, 4 RGBA
};

// The header and the IDAT chunks' data, in order, of a plain PNG.
struct Chunks {
  Header header;
  std::vector<std::span<const uint8_t>> data;
};

std::optional<Header> parseHeader(const uint8_t* data) {
  Header h;
  h.width = bigEndian(data);
  h.height = bigEndian(data + 4);
  const uint8_t depth = data[8], colour = data[9];
  const uint8_t compression = data[10], filter = data[11], interlace = data[12];
  if (h.width == 0 || h.height == 0 || h.width > INT32_MAX || h.height > INT32_MAX) return {};
  if (depth != 8 || compression != 0 || filter != 0 || interlace != 0) return {};
  switch (colour) {
    case 0:
      h.channels = 1;
      break;
    case 4:
      h.channels = 2;
      break;
    case 2:
      h.channels = 3;
      break;
    case 6:
      h.channels = 4;
      break;
    default:
      return {};  // palette, or invalid
  }
  if (uint64_t{h.width} * h.height > kMaxPixels) return {};
  return h;
}

std::optional<Chunks> parseChunks(std::span<const uint8_t> bytes) {
  Chunks chunks;
  size_t at = kSignature.size();
  bool have_header = false, in_data = false, data_ended = false;
  while (true) {
    if (bytes.size() - at < 12) return {};  // truncated: no IEND
    const uint32_t length = bigEndian(&bytes[at]);
    const uint8_t* type = &bytes[at + 4];
    if (length > INT32_MAX || bytes.size() - at - 12 < length || !isChunkType(type)) return {};
    const uint8_t* body = type + 4;
    const uint32_t crc = static_cast<uint32_t>(libdeflate_crc32(0, type, length + 4));
    if (crc != bigEndian(body + length)) return {};
    at += 12 + size_t{length};
    const std::string_view name(reinterpret_cast<const char*>(type), 4);
    if (!have_header) {
      if (name != "IHDR" || length != 13) return {};
      const std::optional<Header> header = parseHeader(body);
      if (!header) return {};
      chunks.header = *header;
      have_header = true;
      continue;
    }
    if (name == "IDAT") {
      if (data_ended) return {};  // image data must be one run of chunks
      in_data = true;
      chunks.data.emplace_back(body, length);
      continue;
    }
    data_ended = in_data;
    if (name == "IEND") break;
    // Any other critical chunk (PLTE, IHDR again, unknown) is not plain. Of the ancillary
    // ones, a transparent colour and EXIF orientation change what OpenCV returns.
    if ((type[0] & 0x20) == 0 || name == "tRNS" || name == "eXIf") return {};
  }
  if (chunks.data.empty()) return {};
  return chunks;
}

// The compressed image in one piece: the one IDAT chunk, or all of them joined in `joined`.
std::span<const uint8_t> compressedImage(const Chunks& chunks, std::vector<uint8_t>& joined) {
  if (chunks.data.size() == 1) return chunks.data.front();
  size_t total = 0;
  for (const auto& d : chunks.data) total += d.size();
  joined.reserve(total);
  for (const auto& d : chunks.data) joined.insert(joined.end(), d.begin(), d.end());
  return joined;
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

// The filtered scanlines (a filter byte, then the row), or false where the stream is damaged
// or does not hold exactly that many bytes.
bool inflate(std::span<const uint8_t> compressed, uint8_t* out, size_t size) {
  thread_local std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> decompressor(
      libdeflate_alloc_decompressor());
  if (!decompressor) return false;
  size_t read = 0, written = 0;
  const libdeflate_result r = libdeflate_zlib_decompress_ex(
      decompressor.get(), compressed.data(), compressed.size(), out, size, &read, &written);
  return r == LIBDEFLATE_SUCCESS && read == compressed.size() && written == size;
}

uint8_t paeth(int a, int b, int c) {
  const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
  if (pa <= pb && pa <= pc) return static_cast<uint8_t>(a);
  return static_cast<uint8_t>(pb <= pc ? b : c);
}

// The filters that predict from the left (sub 1, average 3, Paeth 4), for `Bpp` bytes a
// pixel. The left and upper-left pixels stay in registers: through memory, each byte would
// wait for the store of the one a pixel before it.
template <int Filter, size_t Bpp>
void unfilterFromLeft(uint8_t* row, const uint8_t* prior, size_t length) {
  std::array<uint8_t, Bpp> left{}, upper_left{};
  for (size_t i = 0; i < length; i += Bpp) {
    for (size_t c = 0; c < Bpp; ++c) {
      uint8_t predicted = left[c];
      if constexpr (Filter == 3) predicted = static_cast<uint8_t>((left[c] + prior[i + c]) >> 1);
      if constexpr (Filter == 4) predicted = paeth(left[c], prior[i + c], upper_left[c]);
      if constexpr (Filter == 4) upper_left[c] = prior[i + c];
      left[c] = static_cast<uint8_t>(row[i + c] + predicted);
      row[i + c] = left[c];
    }
  }
}

template <size_t Bpp>
bool unfilterRow(uint8_t filter, uint8_t* row, const uint8_t* prior, size_t length) {
  switch (filter) {
    case 0:
      return true;
    case 1:
      unfilterFromLeft<1, Bpp>(row, prior, length);
      return true;
    case 2:
      for (size_t i = 0; i < length; ++i) row[i] = static_cast<uint8_t>(row[i] + prior[i]);
      return true;
    case 3:
      unfilterFromLeft<3, Bpp>(row, prior, length);
      return true;
    case 4:
      unfilterFromLeft<4, Bpp>(row, prior, length);
      return true;
    default:
      return false;
  }
}

// Undoes a scanline's filter in place; `prior` is the row above, already unfiltered (zeros
// for the first). False for an unknown filter.
bool unfilter(uint8_t filter, uint8_t* row, const uint8_t* prior, size_t length, size_t bpp) {
  switch (bpp) {
    case 1:
      return unfilterRow<1>(filter, row, prior, length);
    case 2:
      return unfilterRow<2>(filter, row, prior, length);
    case 3:
      return unfilterRow<3>(filter, row, prior, length);
    default:
      return unfilterRow<4>(filter, row, prior, length);
  }
}

// One unfiltered row of `In` channels (PNG's order: grey or RGB, then alpha) as `Out` in
// OpenCV's (BGR, then alpha).
template <int In, int Out>
void convertRow(const uint8_t* in, uint8_t* out, uint32_t width) {
  if constexpr (In == 1 && Out == 1) {
    std::memcpy(out, in, width);
  } else {
    for (uint32_t x = 0; x < width; ++x, in += In, out += Out) {
      if constexpr (In <= 2) {
        out[0] = out[1] = out[2] = in[0];
      } else {
        out[0] = in[2];
        out[1] = in[1];
        out[2] = in[0];
        if constexpr (Out == 4) out[3] = in[3];
      }
    }
  }
}

using RowConversion = void (*)(const uint8_t*, uint8_t*, uint32_t);

RowConversion rowConversion(int in_channels, int out_channels) {
  if (out_channels == 1) return convertRow<1, 1>;
  if (out_channels == 4) return convertRow<4, 4>;
  switch (in_channels) {
    case 1:
      return convertRow<1, 3>;
    case 2:
      return convertRow<2, 3>;
    case 3:
      return convertRow<3, 3>;
    default:
      return convertRow<4, 3>;
  }
}

// The channels cv::imdecode gives for these flags and this file, or 0 where it is not ours.
int outputChannels(int file_channels, int flags) {
  switch (flags) {
    case cv::IMREAD_COLOR:
      return 3;
    case cv::IMREAD_GRAYSCALE:
      return file_channels == 1 ? 1 : 0;
    case cv::IMREAD_UNCHANGED:
      return file_channels == 2 ? 0 : file_channels;
    default:
      return 0;
  }
}

}  // namespace

bool hasPngSignature(std::span<const uint8_t> bytes) {
  return bytes.size() >= kSignature.size() &&
         std::equal(kSignature.begin(), kSignature.end(), bytes.begin());
}

std::optional<cv::Mat> decodePlainPng(std::span<const uint8_t> bytes, int flags) {
  if (!hasPngSignature(bytes)) return {};
  const std::optional<Chunks> chunks = parseChunks(bytes);
  if (!chunks) return {};
  const Header& h = chunks->header;
  const int out_channels = outputChannels(h.channels, flags);
  if (out_channels == 0) return {};
  const size_t bpp = static_cast<size_t>(h.channels);
  const size_t stride = 1 + size_t{h.width} * bpp;
  const uint64_t size = uint64_t{stride} * h.height;
  std::vector<uint8_t> joined;
  const std::span<const uint8_t> compressed = compressedImage(*chunks, joined);
  if (size > kMaxInflation * compressed.size() + 1024) return {};
  // Kept per thread for the next image of a folder: a new buffer of a frame's size would be
  // fresh pages from the kernel each time (a 640 x 480 frame: 225 faults, about 2 ms here).
  // Beyond a 4K RGBA frame's size, one image's own buffer: a single huge file must not leave
  // its memory held for the thread's life.
  thread_local std::vector<uint8_t> kept;
  std::vector<uint8_t> own;
  std::vector<uint8_t>& scanlines = size <= kMaxKeptScanlines ? kept : own;
  if (scanlines.size() < size) scanlines.resize(static_cast<size_t>(size));
  uint8_t* const raw = scanlines.data();
  if (!inflate(compressed, raw, static_cast<size_t>(size))) return {};
  const std::vector<uint8_t> zeros(stride - 1, 0);
  cv::Mat image(static_cast<int>(h.height), static_cast<int>(h.width), CV_8UC(out_channels));
  const RowConversion convert = rowConversion(h.channels, out_channels);
  const uint8_t* prior = zeros.data();
  for (uint32_t y = 0; y < h.height; ++y) {
    uint8_t* line = raw + size_t{y} * stride;
    if (!unfilter(line[0], line + 1, prior, stride - 1, bpp)) return {};
    convert(line + 1, image.ptr<uint8_t>(static_cast<int>(y)), h.width);
    prior = line + 1;
  }
  return image;
}

}  // namespace semap

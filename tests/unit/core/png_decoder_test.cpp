// The plain-PNG decoder (core/png_decoder.h) against OpenCV's own decoder, on files written
// here with every colour type, filter and chunk layout a PNG writer may choose, and on
// OpenCV's. Where the decoder answers, its image is OpenCV's to the byte; what it must leave
// to OpenCV (other kinds of PNG, damage) it leaves.
#include "core/png_decoder.h"

#include <gtest/gtest.h>
#include <libdeflate.h>

#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

namespace semap {
namespace {

// A PNG from its rows in PNG's own channel order, each row filtered by filters[row % size].
struct PngWriter {
  int width = 0, height = 0;
  int colour_type = 2;  // 0 grey, 2 RGB, 4 grey and alpha, 6 RGBA
  std::vector<uint8_t> filters = {0};
  size_t idat_size = 1 << 20;  // the data split into chunks of this many bytes
  std::vector<std::pair<std::string, std::string>> chunks_before_data;
  uint8_t interlace = 0;

  int channels() const {
    return colour_type == 0 ? 1 : colour_type == 4 ? 2 : colour_type == 2 ? 3 : 4;
  }

  std::vector<uint8_t> write(const std::vector<uint8_t>& pixels) const {
    const size_t bpp = static_cast<size_t>(channels());
    const size_t row = static_cast<size_t>(width) * bpp;
    std::vector<uint8_t> filtered;
    for (int y = 0; y < height; ++y) {
      const uint8_t filter = filters[static_cast<size_t>(y) % filters.size()];
      filtered.push_back(filter);
      const uint8_t* x = &pixels[static_cast<size_t>(y) * row];
      const uint8_t* up = y > 0 ? x - row : nullptr;
      for (size_t i = 0; i < row; ++i) {
        const int a = i >= bpp ? x[i - bpp] : 0, b = up ? up[i] : 0;
        const int c = up && i >= bpp ? up[i - bpp] : 0;
        int predicted = 0;
        if (filter == 1) predicted = a;
        if (filter == 2) predicted = b;
        if (filter == 3) predicted = (a + b) / 2;
        if (filter == 4) {
          const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
          predicted = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
        }
        filtered.push_back(static_cast<uint8_t>(x[i] - predicted));
      }
    }
    libdeflate_compressor* compressor = libdeflate_alloc_compressor(6);
    std::vector<uint8_t> compressed(libdeflate_zlib_compress_bound(compressor, filtered.size()));
    compressed.resize(libdeflate_zlib_compress(compressor, filtered.data(), filtered.size(),
                                               compressed.data(), compressed.size()));
    libdeflate_free_compressor(compressor);

    std::vector<uint8_t> png = {137, 80, 78, 71, 13, 10, 26, 10};
    std::string header(13, '\0');
    for (int i = 0; i < 4; ++i) {
      header[static_cast<size_t>(i)] = static_cast<char>(width >> (24 - 8 * i));
      header[static_cast<size_t>(4 + i)] = static_cast<char>(height >> (24 - 8 * i));
    }
    header[8] = 8;
    header[9] = static_cast<char>(colour_type);
    header[12] = static_cast<char>(interlace);
    appendChunk(png, "IHDR", header);
    for (const auto& [type, body] : chunks_before_data) appendChunk(png, type, body);
    for (size_t at = 0; at < compressed.size(); at += idat_size)
      appendChunk(png, "IDAT",
                  std::string(compressed.begin() + static_cast<long>(at),
                              compressed.begin() +
                                  static_cast<long>(std::min(compressed.size(), at + idat_size))));
    appendChunk(png, "IEND", "");
    return png;
  }

  static void appendChunk(std::vector<uint8_t>& png, const std::string& type,
                          const std::string& body) {
    const uint32_t length = static_cast<uint32_t>(body.size());
    for (int i = 0; i < 4; ++i) png.push_back(static_cast<uint8_t>(length >> (24 - 8 * i)));
    const std::string typed = type + body;
    png.insert(png.end(), typed.begin(), typed.end());
    const uint32_t crc = static_cast<uint32_t>(libdeflate_crc32(0, typed.data(), typed.size()));
    for (int i = 0; i < 4; ++i) png.push_back(static_cast<uint8_t>(crc >> (24 - 8 * i)));
  }
};

// Pixels with smooth runs and noise, so that every filter meets every kind of neighbour.
std::vector<uint8_t> somePixels(size_t count, uint32_t seed) {
  std::mt19937 random(seed);
  std::vector<uint8_t> pixels(count);
  for (size_t i = 0; i < count; ++i)
    pixels[i] = static_cast<uint8_t>(i % 7 < 4 ? (i * 3) & 255 : random() & 255);
  return pixels;
}

cv::Mat openCv(const std::vector<uint8_t>& png, int flags) {
  return cv::imdecode(
      cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<uint8_t*>(png.data())), flags);
}

void expectSameAsOpenCv(const std::optional<cv::Mat>& ours, const cv::Mat& theirs,
                        const std::string& what) {
  ASSERT_TRUE(ours.has_value()) << what;
  ASSERT_EQ(ours->type(), theirs.type()) << what;
  ASSERT_EQ(ours->size(), theirs.size()) << what;
  EXPECT_EQ(cv::norm(*ours, theirs, cv::NORM_INF), 0.0) << what;
}

constexpr int kFlags[] = {cv::IMREAD_COLOR, cv::IMREAD_GRAYSCALE, cv::IMREAD_UNCHANGED};

// Whether the decoder answers for this file kind and flags (the rest is OpenCV's).
bool answers(int colour_type, int flags) {
  if (flags == cv::IMREAD_GRAYSCALE) return colour_type == 0;
  if (flags == cv::IMREAD_UNCHANGED) return colour_type != 4;
  return true;
}

TEST(PngDecoder, EveryColourTypeFilterAndChunkSplitDecodesAsOpenCvDoes) {
  int decoded = 0;
  for (int colour_type : {0, 2, 4, 6})
    for (const std::vector<uint8_t>& filters :
         std::vector<std::vector<uint8_t>>{{0}, {1}, {2}, {3}, {4}, {0, 1, 2, 3, 4}, {4, 3, 2, 1}})
      for (const auto& [width, height] : {std::pair{1, 1}, {5, 3}, {33, 17}})
        for (size_t idat_size : {size_t{1} << 20, size_t{7}}) {
          PngWriter writer{width, height, colour_type, filters, idat_size, {}, 0};
          const std::vector<uint8_t> png =
              writer.write(somePixels(static_cast<size_t>(width * height * writer.channels()),
                                      static_cast<uint32_t>(width + colour_type)));
          for (int flags : kFlags) {
            const std::string what =
                "colour type " + std::to_string(colour_type) + ", " + std::to_string(width) + "x" +
                std::to_string(height) + ", filters from " + std::to_string(filters[0]) +
                ", chunks of " + std::to_string(idat_size) + ", flags " + std::to_string(flags);
            const std::optional<cv::Mat> ours = decodePlainPng(png, flags);
            if (!answers(colour_type, flags)) {
              EXPECT_FALSE(ours.has_value()) << what;
              continue;
            }
            expectSameAsOpenCv(ours, openCv(png, flags), what);
            ++decoded;
          }
        }
  // All of them but IMREAD_GRAYSCALE on colour files and IMREAD_UNCHANGED on grey and alpha.
  EXPECT_EQ(decoded, 4 * 7 * 3 * 2 * 3 - 7 * 3 * 2 * (3 + 1));
}

TEST(PngDecoder, OpenCvsOwnFilesDecodeAsOpenCvDoes) {
  const std::vector<uint8_t> values = somePixels(64 * 48 * 4, 7);
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4}) {
    cv::Mat image(48, 64, type);
    std::copy_n(values.begin(), image.total() * image.elemSize(), image.data);
    for (int level : {0, 1, 9}) {
      std::vector<uint8_t> png;
      ASSERT_TRUE(cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, level}));
      for (int flags : kFlags) {
        if (flags == cv::IMREAD_GRAYSCALE && type != CV_8UC1) continue;
        expectSameAsOpenCv(decodePlainPng(png, flags), openCv(png, flags),
                           "type " + std::to_string(type) + " level " + std::to_string(level));
      }
    }
  }
}

// Beyond 64 MiB of scanlines an image decodes in a buffer of its own (a thread keeps only
// smaller ones); then a small one again in the kept buffer.
TEST(PngDecoder, AnImageBeyondTheKeptBufferDecodesAsOpenCvDoes) {
  PngWriter big{4097, 4096, 6, {1, 2}, 1 << 20, {}, 0};
  std::vector<uint8_t> pixels(size_t{4097} * 4096 * 4);
  for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<uint8_t>((i * 7) >> 9);
  const std::vector<uint8_t> png = big.write(pixels);
  expectSameAsOpenCv(decodePlainPng(png, cv::IMREAD_UNCHANGED), openCv(png, cv::IMREAD_UNCHANGED),
                     "4097 x 4096 RGBA");
  PngWriter small{9, 4, 2, {0, 1, 2, 3, 4}, 1 << 20, {}, 0};
  const std::vector<uint8_t> small_png = small.write(somePixels(9 * 4 * 3, 11));
  expectSameAsOpenCv(decodePlainPng(small_png, cv::IMREAD_COLOR),
                     openCv(small_png, cv::IMREAD_COLOR), "9 x 4 RGB after it");
}

TEST(PngDecoder, AncillaryChunksThatChangeNothingAreSkipped) {
  PngWriter writer{
      9,  4,
      2,  {0, 1, 2, 3, 4},
      16, {{"tEXt", std::string("Software\0semap", 14)}, {"pHYs", std::string(9, '\1')}},
      0};
  const std::vector<uint8_t> png = writer.write(somePixels(9 * 4 * 3, 3));
  expectSameAsOpenCv(decodePlainPng(png, cv::IMREAD_COLOR), openCv(png, cv::IMREAD_COLOR), "");
}

TEST(PngDecoder, OtherKindsOfPngAndDamageAreLeftToOpenCv) {
  const std::vector<uint8_t> pixels = somePixels(12 * 6 * 3, 5);
  const PngWriter plain{12, 6, 2, {0, 4}, 1 << 20, {}, 0};
  const std::vector<uint8_t> good = plain.write(pixels);
  ASSERT_TRUE(decodePlainPng(good, cv::IMREAD_COLOR).has_value());

  // Not PNG at all, or nothing.
  EXPECT_FALSE(decodePlainPng(std::vector<uint8_t>{1, 2, 3}, cv::IMREAD_COLOR));
  EXPECT_FALSE(decodePlainPng({}, cv::IMREAD_COLOR));
  // Flags beyond the three.
  EXPECT_FALSE(decodePlainPng(good, cv::IMREAD_ANYDEPTH | cv::IMREAD_COLOR));
  EXPECT_FALSE(decodePlainPng(good, cv::IMREAD_REDUCED_COLOR_2));
  // 16-bit depth, from OpenCV.
  std::vector<uint8_t> deep;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(4, 4, CV_16U, cv::Scalar(40000)), deep));
  EXPECT_FALSE(decodePlainPng(deep, cv::IMREAD_UNCHANGED));
  // Interlaced, a transparent colour, EXIF orientation, a palette.
  PngWriter other = plain;
  other.interlace = 1;
  EXPECT_FALSE(decodePlainPng(other.write(pixels), cv::IMREAD_COLOR));
  other = plain;
  other.chunks_before_data = {{"tRNS", std::string(6, '\0')}};
  EXPECT_FALSE(decodePlainPng(other.write(pixels), cv::IMREAD_COLOR));
  other.chunks_before_data = {{"eXIf", "MM"}};
  EXPECT_FALSE(decodePlainPng(other.write(pixels), cv::IMREAD_COLOR));
  other.chunks_before_data = {{"PLTE", std::string(6, '\0')}};
  EXPECT_FALSE(decodePlainPng(other.write(pixels), cv::IMREAD_COLOR));
  // A flipped bit anywhere after the signature: a chunk's checksum no longer matches.
  for (size_t at = 8; at < good.size(); at += 5) {
    std::vector<uint8_t> damaged = good;
    damaged[at] ^= 0x10;
    EXPECT_FALSE(decodePlainPng(damaged, cv::IMREAD_COLOR)) << "byte " << at;
  }
  // Cut short anywhere: IEND is missing.
  for (size_t size = 0; size < good.size(); size += 3)
    EXPECT_FALSE(decodePlainPng(std::span(good.data(), size), cv::IMREAD_COLOR)) << size;
  // An unknown filter byte, behind valid checksums.
  PngWriter bad_filter = plain;
  bad_filter.filters = {5};
  EXPECT_FALSE(decodePlainPng(bad_filter.write(pixels), cv::IMREAD_COLOR));
  // Image data of the wrong size for the header.
  PngWriter short_rows = plain;
  short_rows.height = 5;
  std::vector<uint8_t> lying = short_rows.write(pixels);
  lying[16 + 3 + 4] = 6;  // IHDR's height, then its checksum made right again
  const uint32_t crc = static_cast<uint32_t>(libdeflate_crc32(0, &lying[12], 17));
  for (int i = 0; i < 4; ++i)
    lying[29 + static_cast<size_t>(i)] = static_cast<uint8_t>(crc >> (24 - 8 * i));
  EXPECT_FALSE(decodePlainPng(lying, cv::IMREAD_COLOR));
  short_rows.height = 6;
  EXPECT_TRUE(decodePlainPng(short_rows.write(pixels), cv::IMREAD_COLOR));
}

}  // namespace
}  // namespace semap

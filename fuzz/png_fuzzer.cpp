// PNG files (image folders, uploads): where the plain-PNG decoder answers, its image is the one
// OpenCV's decoder gives for the same bytes and flags, to the byte; where it does not, OpenCV
// decides. Any difference is a finding.
#include <libdeflate.h>

#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "core/png_decoder.h"
#include "fuzz_check.h"

using namespace semap;

namespace {

uint32_t bigEndian(const uint8_t* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}

// The input with every whole chunk's checksum made right, so that mutations reach past the
// checksum test into the header, chunk order, inflation and filters.
std::vector<uint8_t> withChecksumsFixed(const uint8_t* data, size_t size) {
  std::vector<uint8_t> fixed(data, data + size);
  for (size_t at = 8; size >= 12 && at <= size - 12;) {
    const uint32_t length = bigEndian(&fixed[at]);
    if (length > size - 12 - at) break;
    const uint32_t crc = static_cast<uint32_t>(libdeflate_crc32(0, &fixed[at + 4], length + 4));
    for (int i = 0; i < 4; ++i)
      fixed[at + 8 + length + static_cast<size_t>(i)] = static_cast<uint8_t>(crc >> (24 - 8 * i));
    at += 12 + size_t{length};
  }
  return fixed;
}

void checkAgainstOpenCv(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  for (int flags : {cv::IMREAD_COLOR, cv::IMREAD_GRAYSCALE, cv::IMREAD_UNCHANGED}) {
    const std::optional<cv::Mat> ours = decodePlainPng(bytes, flags);
    if (!ours) continue;
    fuzz::check(!ours->empty(), "an answer with no image");
    cv::Mat theirs;
    try {
      theirs = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8U, const_cast<uint8_t*>(data)),
                            flags);
    } catch (const cv::Exception&) {
    }
    fuzz::check(!theirs.empty(), "decoded a file OpenCV refuses");
    fuzz::check(ours->type() == theirs.type() && ours->size() == theirs.size(),
                "decoded to another type or size than OpenCV");
    fuzz::check(cv::norm(*ours, theirs, cv::NORM_INF) == 0, "decoded other pixels than OpenCV");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  checkAgainstOpenCv(data, size);
  const std::vector<uint8_t> fixed = withChecksumsFixed(data, size);
  checkAgainstOpenCv(fixed.data(), fixed.size());
  return 0;
}

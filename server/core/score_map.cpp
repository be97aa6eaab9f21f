#include "core/score_map.h"

#include <cstring>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <string>

#include "core/atomic_file.h"

namespace semap {
namespace {

constexpr char kMagic[] = "\x93NUMPY";  // NumPy format 1.0: magic, version 1.0, header length

}  // namespace

int ScoreMap::argmax(int x, int y) const {
  const uint8_t* p = pixel(x, y);
  int best = 0;
  for (int c = 1; c < classes; ++c)
    if (p[c] > p[best]) best = c;
  return best;
}

void saveNpy(const ScoreMap& scores, const std::filesystem::path& file) {
  std::string header = "{'descr': '|u1', 'fortran_order': False, 'shape': (" +
                       std::to_string(scores.height) + ", " + std::to_string(scores.width) + ", " +
                       std::to_string(scores.classes) + "), }";
  // Magic (6) + version (2) + length (2) + header + '\n' is padded to a multiple of 64.
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  const auto header_length = static_cast<uint16_t>(header.size());

  std::string bytes(kMagic, 6);
  bytes += {'\x01', '\x00', static_cast<char>(header_length & 0xff),
            static_cast<char>(header_length >> 8)};
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(scores.data.data()), scores.data.size());
  writeFileAtomically(file, bytes);
}

ScoreMap loadNpy(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open score map " + file.string());
  char prefix[10];
  in.read(prefix, 10);
  if (!in || std::memcmp(prefix, kMagic, 6) != 0)
    throw std::runtime_error(file.string() + ": not a NumPy .npy file");
  if (prefix[6] != 1)
    throw std::runtime_error(file.string() + ": unsupported .npy version " +
                             std::to_string(int(prefix[6])));
  const size_t length = static_cast<uint8_t>(prefix[8]) | (static_cast<uint8_t>(prefix[9]) << 8);
  std::string header(length, '\0');
  in.read(header.data(), static_cast<std::streamsize>(length));
  static const std::regex kHeader(
      R"(\{\s*'descr'\s*:\s*'\|u1'\s*,\s*'fortran_order'\s*:\s*False\s*,\s*'shape'\s*:\s*\(\s*(\d+)\s*,\s*(\d+)\s*,\s*(\d+)\s*\)\s*,?\s*\}\s*)");
  std::smatch match;
  if (!in || !std::regex_match(header, match, kHeader))
    throw std::runtime_error(file.string() +
                             ": expected a uint8 array of shape (height, width, classes)");
  // Bounds keep a hostile header from asking for terabytes: 16k pixels a side, 254 classes.
  const long height = std::stol(match[1].str().substr(0, 9));
  const long width = std::stol(match[2].str().substr(0, 9));
  const long classes = std::stol(match[3].str().substr(0, 9));
  if (width < 1 || height < 1 || width > 16384 || height > 16384 || classes < 1 || classes > 254)
    throw std::runtime_error(file.string() + ": implausible score map shape");
  ScoreMap scores(static_cast<int>(width), static_cast<int>(height), static_cast<int>(classes));
  in.read(reinterpret_cast<char*>(scores.data.data()),
          static_cast<std::streamsize>(scores.data.size()));
  if (!in) throw std::runtime_error(file.string() + ": truncated score data");
  return scores;
}

}  // namespace semap

#include "net/url.h"

#include <cstdint>

namespace semap::net {
namespace {

int hexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

bool isUtf8(std::string_view text) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(text[i]); };
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = byte(i);
    size_t length;
    uint32_t code;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      length = 2, code = c & 0x1Fu;
    } else if ((c & 0xF0) == 0xE0) {
      length = 3, code = c & 0x0Fu;
    } else if ((c & 0xF8) == 0xF0) {
      length = 4, code = c & 0x07u;
    } else {
      return false;  // a continuation byte first, or 0xF8 and above
    }
    if (i + length > text.size()) return false;
    for (size_t k = 1; k < length; ++k) {
      if ((byte(i + k) & 0xC0) != 0x80) return false;
      code = (code << 6) | (byte(i + k) & 0x3Fu);
    }
    // The shortest form only, no UTF-16 surrogates, nothing beyond U+10FFFF.
    static constexpr uint32_t kSmallest[] = {0, 0, 0x80, 0x800, 0x10000};
    if (code < kSmallest[length] || (code >= 0xD800 && code <= 0xDFFF) || code > 0x10FFFF)
      return false;
    i += length;
  }
  return true;
}

SplitTarget splitTarget(std::string_view target) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return {target, {}};
  return {target.substr(0, q), target.substr(q + 1)};
}

std::optional<std::string> percentDecode(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (c == '%') {
      if (i + 2 >= text.size()) return std::nullopt;  // needs two hex digits
      const int hi = hexValue(text[i + 1]);
      const int lo = hexValue(text[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      c = static_cast<char>(hi * 16 + lo);
      i += 2;
    }
    if (c == '\0') return std::nullopt;
    out.push_back(c);
  }
  if (!isUtf8(out)) return std::nullopt;
  return out;
}

std::optional<std::string> safeRelativePath(std::string_view encoded_path) {
  if (encoded_path.empty() || encoded_path.front() != '/') return std::nullopt;
  std::string relative;
  size_t start = 1;
  while (start <= encoded_path.size()) {
    size_t end = encoded_path.find('/', start);
    if (end == std::string_view::npos) end = encoded_path.size();
    const std::string_view raw = encoded_path.substr(start, end - start);
    const bool last = end == encoded_path.size();
    if (raw.empty()) {
      if (!last) return std::nullopt;  // "//" inside the path
      relative += relative.empty() ? "index.html" : "/index.html";
      break;
    }
    const std::optional<std::string> segment = percentDecode(raw);
    if (!segment || *segment == "." || *segment == ".." ||
        segment->find_first_of("/\\") != std::string::npos)
      return std::nullopt;
    if (!relative.empty()) relative += '/';
    relative += *segment;
    start = end + 1;
    if (last) break;
  }
  return relative;
}

}  // namespace semap::net

// Request targets: splitting, percent-decoding and the mapping of a path to a file under
// the viewer's root, the only way a request reaches the filesystem.
#include <string>

#include "fuzz_check.h"
#include "net/url.h"

using namespace semap;

namespace {

// What safeRelativePath promises: relative, forward slashes only, no NUL, and no empty, "."
// or ".." segment, so that it stays under the root it is joined to.
void checkRelative(const std::string& path) {
  fuzz::check(!path.empty() && path.front() != '/', "safe path is empty or absolute");
  fuzz::check(path.find('\0') == std::string::npos, "safe path holds a NUL");
  fuzz::check(path.find('\\') == std::string::npos, "safe path holds a backslash");
  size_t start = 0;
  while (start <= path.size()) {
    const size_t end = std::min(path.find('/', start), path.size());
    const std::string segment = path.substr(start, end - start);
    fuzz::check(!segment.empty() && segment != "." && segment != "..",
                "safe path has an empty, '.' or '..' segment: " + path);
    start = end + 1;
  }
}

std::string percentEncode(std::string_view text) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (const unsigned char c : text) {
    out += '%';
    out += hex[c >> 4];
    out += hex[c & 15];
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view target = fuzz::text(data, size);
  const net::SplitTarget split = net::splitTarget(target);
  fuzz::check(split.path.size() + split.query.size() <= target.size(), "split grew the target");
  fuzz::check(split.path.find('?') == std::string_view::npos, "path part holds a '?'");

  if (const std::optional<std::string> decoded = net::percentDecode(target)) {
    fuzz::check(decoded->size() <= target.size(), "decoding grew the text");
    fuzz::check(decoded->find('\0') == std::string::npos, "decoded text holds a NUL");
    fuzz::check(net::isUtf8(*decoded), "decoded text is not UTF-8");
    fuzz::check(net::percentDecode(percentEncode(*decoded)) == decoded, "decode(encode(x)) != x");
  }
  if (const std::optional<std::string> relative = net::safeRelativePath(split.path))
    checkRelative(*relative);
  return 0;
}

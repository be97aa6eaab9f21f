// The executables' operator new (core/huge_page_new.cpp): big blocks on 2 MiB boundaries,
// advised as huge pages; small ones from malloc as before. The sanitizer builds keep their
// own operator new.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace semap {
namespace {

constexpr uintptr_t kHugePage = uintptr_t{2} << 20;
#if defined(SEMAP_SANITIZED)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// The VmFlags of the mapping that holds `p`, from /proc/self/smaps.
std::string mappingFlags(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto address = reinterpret_cast<uintptr_t>(p);
  bool inside = false;
  for (std::string line; std::getline(smaps, line);) {
    uintptr_t begin = 0, end = 0;
    char dash = 0;
    std::istringstream range(line);
    if (range >> std::hex >> begin >> dash >> end && dash == '-') {
      inside = begin <= address && address < end;
    } else if (inside && line.starts_with("VmFlags:")) {
      return line;
    }
  }
  return "";
}

TEST(HugePageNew, BigBlocksStartOnHugePagesAndAreAdvised) {
  if (kSanitized) GTEST_SKIP() << "the sanitizer's operator new is in use";
  for (size_t bytes : {kHugePage, 3 * kHugePage + 1, size_t{64} << 20}) {
    const std::vector<char> block(bytes);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(block.data()) % kHugePage, 0u) << bytes;
    if (std::filesystem::exists("/sys/kernel/mm/transparent_hugepage/enabled")) {
      EXPECT_NE(mappingFlags(block.data()).find(" hg"), std::string::npos) << bytes;
    }
  }
  const auto small = std::make_unique<char[]>(1000);
  EXPECT_NE(small.get(), nullptr);
}

}  // namespace
}  // namespace semap

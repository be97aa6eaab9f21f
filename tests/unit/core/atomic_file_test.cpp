// Atomic files: the content appears whole under its name or not at all; a writer that fails
// part-way leaves neither the file nor its partial copy, and the error propagates.
#include "core/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "support/temp_dir.h"

namespace semap {
namespace {

namespace fs = std::filesystem;

std::string contents(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(AtomicFile, WritesWholeAndReplaces) {
  test::TempDir dir("atomic");
  const fs::path file = dir.path() / "a.txt";
  writeFileAtomically(file, "first");
  writeFileAtomically(file, [](std::ostream& out) { out << "second, " << 2; });
  EXPECT_EQ(contents(file), "second, 2");
  EXPECT_FALSE(fs::exists(file.string() + ".partial"));
}

TEST(AtomicFile, AWriterThatThrowsLeavesTheOldFileAndNoPartial) {
  test::TempDir dir("atomic");
  const fs::path file = dir.path() / "a.txt";
  writeFileAtomically(file, "kept");
  EXPECT_THROW(writeFileAtomically(file,
                                   [](std::ostream& out) {
                                     out << "half";
                                     throw std::invalid_argument("a value that does not fit");
                                   }),
               std::invalid_argument);
  EXPECT_EQ(contents(file), "kept");
  EXPECT_FALSE(fs::exists(file.string() + ".partial"));
  EXPECT_THROW(writeFileAtomically(dir.path() / "no" / "such" / "dir.txt", "x"),
               std::runtime_error);
}

TEST(AtomicFile, PartsWrittenAtOffsetsFromManyThreadsMakeTheWholeFile) {
  test::TempDir dir("atomic");
  const fs::path file = dir.path() / "parts.bin";
  writeFileAtomically(file, "old");
  constexpr size_t kParts = 16, kPart = 100000;
  writeFileAtomicallyAtOffsets(file, [&](const OffsetWriter& out) {
    std::vector<std::thread> threads;
    for (size_t k = kParts; k-- > 0;)  // the last part first: the file grows past its holes
      threads.emplace_back([&, k] { out.write(k * kPart, std::string(kPart, char('a' + k))); });
    for (std::thread& t : threads) t.join();
  });
  std::string expected;
  for (size_t k = 0; k < kParts; ++k) expected += std::string(kPart, char('a' + k));
  EXPECT_EQ(contents(file), expected);
  EXPECT_FALSE(fs::exists(file.string() + ".partial"));

  EXPECT_THROW(writeFileAtomicallyAtOffsets(file,
                                            [](const OffsetWriter& out) {
                                              out.write(0, "half");
                                              throw std::invalid_argument("does not fit");
                                            }),
               std::invalid_argument);
  EXPECT_EQ(contents(file), expected);
  EXPECT_FALSE(fs::exists(file.string() + ".partial"));
}

// A file size limit makes write(2) fail as a full disk would: both writers name the file and
// its error, and leave the old file and no partial one.
TEST(AtomicFile, AFailedWriteIsNamedAndLeavesTheOldFile) {
  test::TempDir dir("atomic");
  const fs::path file = dir.path() / "limited.bin";
  writeFileAtomically(file, "kept");
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  auto old_handler = std::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of the signal
  rlimit limit = old_limit;
  limit.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  auto message = [](const std::function<void()>& write) {
    try {
      write();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string big(100000, 'x');
  const std::string streamed = message([&] { writeFileAtomically(file, big); });
  const std::string at_offsets = message([&] {
    writeFileAtomicallyAtOffsets(file, [&](const OffsetWriter& out) { out.write(0, big); });
  });
  setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);
  for (const std::string& m : {streamed, at_offsets}) {
    EXPECT_NE(m.find("cannot write " + file.string() + ": File too large"), std::string::npos) << m;
  }
  EXPECT_EQ(contents(file), "kept");
  EXPECT_FALSE(fs::exists(file.string() + ".partial"));
}

}  // namespace
}  // namespace semap

// Atomic files: the content appears whole under its name or not at all; a writer that fails
// part-way leaves neither the file nor its partial copy, and the error propagates.
#include "core/atomic_file.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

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

}  // namespace
}  // namespace semap

// PLY tables: ASCII in, binary out, read back unchanged; malformed files are named.
#include "map/ply.h"

#include <gtest/gtest.h>

#include <fstream>

#include "support/temp_dir.h"

namespace semap::map {
namespace {
namespace fs = std::filesystem;

class PlyTest : public ::testing::Test {
 protected:
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return dir_ / name;
  }
  std::string errorOf(const fs::path& file) {
    try {
      readPly(file);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "no error";
  }
  test::TempDir dir_{"ply"};
};

TEST_F(PlyTest, AsciiInBinaryOutRoundTrip) {
  const fs::path ascii =
      write("a.ply",
            "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 3\n"
            "property float x\nproperty float y\nproperty double z\nproperty uchar label\n"
            "end_header\n0 1 2.5 7\n-1 0.25 3 255\n4 5 6 0\n");
  PlyTable t = readPly(ascii);
  ASSERT_EQ(t.rows(), 3u);
  EXPECT_EQ(t.at(1, *t.column("y")), 0.25);
  EXPECT_EQ(t.at(1, *t.column("label")), 255);
  EXPECT_EQ(t.comments.at(0), "made by hand");
  t.addColumn({"confidence", "float"}, {0.5, 0.25, 1.0});
  writePly(dir_ / "b.ply", t);
  const PlyTable back = readPly(dir_ / "b.ply");
  ASSERT_EQ(back.properties.size(), 5u);
  EXPECT_EQ(back.properties[2].type, "double");
  EXPECT_EQ(back.values, t.values);
  EXPECT_FALSE(fs::exists(dir_ / "b.ply.partial"));
  EXPECT_THROW(t.addColumn({"short", "float"}, {1.0}), std::invalid_argument);
}

TEST_F(PlyTest, MalformedFilesAreNamed) {
  EXPECT_NE(errorOf(write("1.ply", "obj\n")).find("not a PLY file"), std::string::npos);
  EXPECT_NE(errorOf(write("2.ply",
                          "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float "
                          "x\nend_header\n"))
                .find("binary_big_endian"),
            std::string::npos);
  EXPECT_NE(
      errorOf(write("3.ply",
                    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n"))
          .find("ends after 1 of 2"),
      std::string::npos);
  EXPECT_NE(
      errorOf(
          write(
              "4.ply",
              "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar int idx\nend_header\n"))
          .find("list properties"),
      std::string::npos);
  EXPECT_NE(
      errorOf(write("5.ply",
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\nend_header\n1\n"))
          .find("unknown property type 'half'"),
      std::string::npos);
  EXPECT_NE(errorOf(write("6.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"))
                .find("end_header"),
            std::string::npos);
}

}  // namespace
}  // namespace semap::map

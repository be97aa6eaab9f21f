// PLY tables: ASCII in, binary out, read back unchanged; malformed files are named.
#include "map/ply.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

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

// Regressions from fuzzing (fuzz/regressions/ply/).
TEST_F(PlyTest, AHeaderClaimingBillionsOfVerticesFailsOnTheMissingData) {
  // Used to allocate 16 GB for the values before reading the first one.
  EXPECT_NE(errorOf(write("big.ply",
                          "ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\n"
                          "property double x\nend_header\n12345678"))
                .find("ends after 1 of 2000000000"),
            std::string::npos);
}

TEST_F(PlyTest, AsciiValuesMustFitTheirType) {
  const auto bad = [&](const std::string& type, const std::string& value) {
    return errorOf(write("v.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty " + type +
                                      " v\nend_header\n" + value + "\n"));
  };
  EXPECT_NE(bad("uchar", "256").find("is not a uchar"), std::string::npos);
  EXPECT_NE(bad("char", "1.5").find("is not a char"), std::string::npos);
  EXPECT_NE(bad("int", "3e9").find("is not a int"), std::string::npos);
  EXPECT_NE(bad("float", "1e39").find("is not a float"), std::string::npos);
  EXPECT_EQ(bad("ushort", "65535"), "no error");
  // A float column holds what a float holds: 0.1 is read as the float nearest to it.
  std::istringstream in(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float v\nend_header\n0.1\n");
  EXPECT_EQ(readPly(in, "stream").values.at(0), static_cast<double>(0.1f));
}

TEST_F(PlyTest, WritingRefusesWhatCannotBeReadBack) {
  PlyTable t;
  t.properties = {{"label", "uchar"}};
  t.values = {300};
  EXPECT_THROW(encodePly(t), std::invalid_argument);
  t.values = {3};
  t.comments = {"two\nlines"};
  EXPECT_THROW(encodePly(t), std::invalid_argument);
  t.comments = {"a carriage\rreturn inside"};
  std::istringstream in(encodePly(t));
  EXPECT_EQ(readPly(in, "stream").comments, t.comments);
}

// Every type at its limits through binary and back, columns added at once, and a truncated
// body named with the vertex it ends at (the reader works in slabs of rows).
TEST_F(PlyTest, EveryTypeAtItsLimitsRoundTripsAndTruncationIsNamed) {
  PlyTable t;
  t.properties = {{"a", "char"}, {"b", "uchar"}, {"c", "short"}, {"d", "ushort"},
                  {"e", "int"},  {"f", "uint"},  {"g", "float"}, {"h", "double"}};
  const size_t rows = 300'000;  // more than one slab
  for (size_t r = 0; r < rows; ++r) {
    const bool low = r % 2 == 0;
    t.values.insert(
        t.values.end(),
        {low ? -128.0 : 127.0, low ? 0.0 : 255.0, low ? -32768.0 : 32767.0, low ? 0.0 : 65535.0,
         low ? -2147483648.0 : 2147483647.0, low ? 0.0 : 4294967295.0,
         static_cast<double>(0.1f * static_cast<float>(r)), 1.0 / 3.0 + static_cast<double>(r)});
  }
  std::vector<double> twice(rows), label(rows);
  for (size_t r = 0; r < rows; ++r) twice[r] = 2.0 * static_cast<double>(r), label[r] = r % 7;
  t.addColumns({{"twice", "double"}, {"label", "uchar"}}, {twice, label});
  ASSERT_EQ(t.properties.size(), 10u);
  EXPECT_EQ(t.at(rows - 1, 8), twice.back());
  EXPECT_EQ(t.at(5, 9), 5.0);
  EXPECT_THROW(t.addColumns({{"x", "float"}}, {{1.0}}), std::invalid_argument);
  EXPECT_THROW(t.addColumns({{"x", "float"}, {"y", "float"}}, {twice}), std::invalid_argument);
  const std::string bytes = encodePly(t);
  {  // The same columns appended as the rows are written: the same bytes.
    PlyTable own = t;
    own.properties.resize(8);
    own.values.clear();
    for (size_t r = 0; r < rows; ++r)
      own.values.insert(own.values.end(), t.values.begin() + static_cast<long>(r * 10),
                        t.values.begin() + static_cast<long>(r * 10 + 8));
    size_t slabs = 0;
    const PlyAppendedColumns appended{{{"twice", "double"}, {"label", "uchar"}},
                                      [&](size_t first, size_t count, double* out) {
                                        ++slabs;
                                        for (size_t r = first; r < first + count; ++r) {
                                          *out++ = twice[r];
                                          *out++ = label[r];
                                        }
                                      }};
    std::ostringstream streamed;
    writePly(streamed, own, appended);
    EXPECT_EQ(streamed.str(), bytes);
    EXPECT_GT(slabs, 1u);
    PlyTable empty;
    std::ostringstream nowhere;
    EXPECT_THROW(writePly(nowhere, empty, appended), std::invalid_argument);
  }
  std::istringstream in(bytes);
  const PlyTable back = readPly(in, "stream");
  EXPECT_EQ(back.values, t.values);

  const std::string cut = bytes.substr(0, bytes.size() - 100);  // ends inside the last rows
  std::istringstream short_in(cut);
  try {
    readPly(short_in, "cut");
    ADD_FAILURE() << "a truncated body was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ends after 299997 of 300000 vertices"), std::string::npos)
        << e.what();
  }
  t.properties[0].type = "quad";
  EXPECT_THROW(encodePly(t), std::invalid_argument);
}

TEST_F(PlyTest, CommentsAndOtherElementsAreKeptOrSkipped) {
  const PlyTable t = readPly(write("c.ply",
                                   "ply\r\nformat ascii 1.0\r\ncomment  two spaces\r\r\n"
                                   "obj_info by hand\nelement vertex 1\nproperty float x\n"
                                   "element face 0\nproperty list uchar int vertex_indices\n"
                                   "end_header\n2\n"));
  EXPECT_EQ(t.comments, (std::vector<std::string>{"two spaces", "by hand"}));
  EXPECT_EQ(t.values, std::vector<double>{2});
}

TEST_F(PlyTest, AMappedBinaryFileReadsAndWritesAsItsTable) {
  // Every type, more rows than a slab, a comment: the mapped file's values are the table's,
  // and written back with columns appended it gives the table's bytes.
  PlyTable t;
  t.properties = {{"a", "char"}, {"b", "uchar"}, {"c", "short"}, {"d", "ushort"},
                  {"e", "int"},  {"f", "uint"},  {"g", "float"}, {"h", "double"}};
  t.comments = {"made by a test"};
  const size_t rows = 200'000;
  for (size_t r = 0; r < rows; ++r)
    t.values.insert(
        t.values.end(),
        {double(int(r % 256) - 128), double(r % 256), -double(r % 30000), double(r % 65536),
         -double(r), double(r) * 3, double(0.25f * static_cast<float>(r)), 1.0 / 3.0 + double(r)});
  const fs::path file = dir_ / "binary.ply";
  writePly(file, t);
  const std::optional<MappedPly> mapped = MappedPly::open(file);
  ASSERT_TRUE(mapped.has_value());
  const PlyTable read = readPly(file);
  ASSERT_EQ(mapped->rows(), read.rows());
  ASSERT_EQ(mapped->properties().size(), read.properties.size());
  EXPECT_EQ(mapped->comments(), read.comments);
  EXPECT_EQ(mapped->column("g"), read.column("g"));
  EXPECT_FALSE(mapped->column("z").has_value());
  for (size_t r = 0; r < rows; r += 997)
    for (size_t c = 0; c < 8; ++c) ASSERT_EQ(mapped->at(r, c), read.at(r, c)) << r << " " << c;

  const PlyAppendedColumns appended{{{"label", "uchar"}, {"q", "float"}},
                                    [](size_t first, size_t count, double* out) {
                                      for (size_t r = first; r < first + count; ++r) {
                                        *out++ = double(r % 11);
                                        *out++ = 0.5 * double(r % 5);
                                      }
                                    }};
  writePly(dir_ / "from_table.ply", read, appended);
  writePly(dir_ / "from_map.ply", *mapped, appended);
  auto bytes = [](const fs::path& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(bytes(dir_ / "from_map.ply"), bytes(dir_ / "from_table.ply"));
  // Files are written a slab per thread at its offset; a stream in order: the same bytes.
  std::ostringstream streamed;
  writePly(streamed, read, appended);
  EXPECT_EQ(bytes(dir_ / "from_table.ply"), streamed.str());
  EXPECT_EQ(bytes(file), encodePly(t));

  // Rows never held as a table, made a slab at a time: the table's bytes.
  const PlyAppendedColumns generated{t.properties, [&](size_t first, size_t count, double* out) {
                                       const size_t width = t.properties.size();
                                       std::copy_n(t.values.begin() + long(first * width),
                                                   count * width, out);
                                     }};
  writePly(dir_ / "generated.ply", rows, generated, t.comments);
  EXPECT_EQ(bytes(dir_ / "generated.ply"), bytes(file));
  const PlyAppendedColumns out_of_range{
      {{"a", "uchar"}}, [](size_t, size_t count, double* out) { std::fill_n(out, count, 300.0); }};
  EXPECT_THROW(writePly(dir_ / "bad.ply", 10, out_of_range), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir_ / "bad.ply"));
}

TEST_F(PlyTest, OnlyBinaryFilesAreMappedAndTruncatedOnesAreNamed) {
  const fs::path ascii =
      write("a.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n");
  EXPECT_FALSE(MappedPly::open(ascii).has_value());
  const fs::path cut = write("cut.ply",
                             "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                             "property float x\nend_header\n" +
                                 std::string(9, '\0'));
  try {
    MappedPly::open(cut);
    ADD_FAILURE() << "a truncated file was mapped";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("binary data ends after 2 of 3 vertices"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(MappedPly::open(dir_ / "missing.ply"), std::runtime_error);
  EXPECT_THROW(MappedPly::open(write("not.ply", "hello\n")), std::runtime_error);
}

}  // namespace
}  // namespace semap::map

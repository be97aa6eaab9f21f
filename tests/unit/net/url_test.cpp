// Request-path decoding: the gate between request targets and the filesystem.
#include "net/url.h"

#include <gtest/gtest.h>

namespace semap::net {
namespace {

TEST(PercentDecode, DecodesAndRejectsMalformedEscapes) {
  EXPECT_EQ(percentDecode("a%20b%2Fc"), "a b/c");
  EXPECT_EQ(percentDecode("%41%62"), "Ab");
  EXPECT_EQ(percentDecode("plus+stays"), "plus+stays");
  EXPECT_FALSE(percentDecode("%"));
  EXPECT_FALSE(percentDecode("%4"));
  EXPECT_FALSE(percentDecode("%G1"));
  EXPECT_FALSE(percentDecode("a%00b"));
}

TEST(SplitTarget, SeparatesQuery) {
  EXPECT_EQ(splitTarget("/a/b?x=1&y").path, "/a/b");
  EXPECT_EQ(splitTarget("/a/b?x=1&y").query, "x=1&y");
  EXPECT_EQ(splitTarget("/a").query, "");
}

TEST(SafeRelativePath, MapsGoodPaths) {
  EXPECT_EQ(safeRelativePath("/"), "index.html");
  EXPECT_EQ(safeRelativePath("/index.html"), "index.html");
  EXPECT_EQ(safeRelativePath("/assets/app-1234.js"), "assets/app-1234.js");
  EXPECT_EQ(safeRelativePath("/docs/"), "docs/index.html");
  EXPECT_EQ(safeRelativePath("/a%20b.txt"), "a b.txt");
  EXPECT_EQ(safeRelativePath("/..a/b..c"), "..a/b..c");  // dots inside names are fine
}

TEST(SafeRelativePath, RefusesEscapes) {
  for (const char* bad : {"", "index.html", "/..", "/../etc/passwd", "/a/../../b", "/%2e%2e/x",
                          "/%2E%2E", "/a/%2e%2e/b", "/.", "/a/./b", "/a%2Fb", "/a%2fb", "/a%5Cb",
                          "/a\\b", "//etc/passwd", "/a//b", "/a%00", "/%zz"})
    EXPECT_FALSE(safeRelativePath(bad)) << bad;
}

}  // namespace
}  // namespace semap::net

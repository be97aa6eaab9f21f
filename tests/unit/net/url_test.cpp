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
  // Names and paths go into JSON replies and SQLite: the result must be UTF-8 (fuzzing
  // found a reply that could not be written).
  EXPECT_EQ(percentDecode("caf%C3%A9"), "caf\xC3\xA9");
  EXPECT_FALSE(percentDecode("%FF"));
  EXPECT_FALSE(percentDecode("%C3"));
}

TEST(IsUtf8, AcceptsShortestFormsOnly) {
  EXPECT_TRUE(isUtf8(""));
  EXPECT_TRUE(isUtf8("plain ascii"));
  EXPECT_TRUE(isUtf8("\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x99\x82"));  // é € 🙂
  EXPECT_FALSE(isUtf8("\x80"));                                   // a continuation byte first
  EXPECT_FALSE(isUtf8("\xC0\xAF"));                               // an overlong '/'
  EXPECT_FALSE(isUtf8("\xED\xA0\x80"));                           // a UTF-16 surrogate
  EXPECT_FALSE(isUtf8("\xF4\x90\x80\x80"));                       // beyond U+10FFFF
  EXPECT_FALSE(isUtf8("\xE2\x82"));                               // cut short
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

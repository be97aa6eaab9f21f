// Tests that need the third-party data beside the repository (../shared, or SEMAP_SHARED_DIR:
// CamVid frames and labels, ENet's weights) skip with the reason when it is absent, so that a
// clone of the repository alone tests green; under CI (CI=true), where the data is provided,
// a missing file fails the test instead.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/paths.h"

namespace semap::test {

inline bool underCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string(ci) == "true";
}

inline std::string missingSharedData(const std::filesystem::path& path, const std::string& what) {
  return what + " not found at " + path.string() +
         " (third-party data: set SEMAP_SHARED_DIR to the shared data folder)";
}

}  // namespace semap::test

// In a test body or SetUp(): skips (fails under CI) when `path` does not exist.
#define SEMAP_REQUIRE_SHARED(path, what)                                              \
  do {                                                                                \
    if (!std::filesystem::exists(path)) {                                             \
      const std::string semap_missing = ::semap::test::missingSharedData(path, what); \
      if (::semap::test::underCi()) FAIL() << semap_missing;                          \
      GTEST_SKIP() << semap_missing;                                                  \
    }                                                                                 \
  } while (0)

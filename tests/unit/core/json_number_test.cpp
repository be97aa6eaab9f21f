// Integers read from outside JSON: range-checked before any conversion.
#include "core/json_number.h"

#include <gtest/gtest.h>

namespace semap {
namespace {

TEST(JsonInt, AcceptsIntegersInRange) {
  EXPECT_EQ(jsonInt(nlohmann::json(640), "width"), 640);
  EXPECT_EQ(jsonInt(nlohmann::json(-3), "k", -5, 5), -3);
  EXPECT_EQ(jsonInt(nlohmann::json(640.0), "width"), 640);  // an integral float
  EXPECT_EQ(jsonInt(nlohmann::json(2147483647u), "n"), 2147483647);
}

TEST(JsonInt, RefusesEverythingElseNamingTheField) {
  for (const nlohmann::json& bad :
       {nlohmann::json(3.2e48), nlohmann::json(-1e300), nlohmann::json(2.5),
        nlohmann::json(std::numeric_limits<double>::quiet_NaN()), nlohmann::json(2147483648u),
        nlohmann::json(18446744073709551615u), nlohmann::json(-2147483649LL), nlohmann::json("640"),
        nlohmann::json(true), nlohmann::json(nullptr)}) {
    try {
      jsonInt(bad, "input.width", 8, 8192);
      ADD_FAILURE() << bad.dump() << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_STREQ(e.what(), "input.width must be an integer in [8, 8192]") << bad.dump();
    }
  }
  EXPECT_THROW(jsonInt(nlohmann::json(3u), "n", 8, 16), std::invalid_argument);  // below min
  EXPECT_THROW(jsonInt(nlohmann::json(7), "n", 8, 16), std::invalid_argument);
}

TEST(JsonIntOr, FallsBackOnlyWhenAbsent) {
  const nlohmann::json object = {{"size_multiple", 16}, {"bad", "x"}};
  EXPECT_EQ(jsonIntOr(object, "size_multiple", 8, 1, 256), 16);
  EXPECT_EQ(jsonIntOr(object, "missing", 8, 1, 256), 8);
  EXPECT_THROW(jsonIntOr(object, "bad", 8), std::invalid_argument);
}

}  // namespace
}  // namespace semap

// SlamOptions as JSON: what `semap slam --options` and `--print-options` rely on.
#include "slam/slam_options.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace semap::slam {
namespace {

TEST(SlamOptions, ComeBackFromTheirJsonAndFromAReport) {
  SlamOptions options;
  options.initialiser.min_track_survival = 0.25f;
  options.optimiser.bundle.max_correction_deg = 3.5;
  options.optimiser.loop_closure = false;
  options.tracker.finest_width = 240;
  const nlohmann::json saved = options.toJson();
  EXPECT_EQ(SlamOptions::fromJson(saved).toJson(), saved);

  const auto file = std::filesystem::path(::testing::TempDir()) / "slam_report.json";
  std::ofstream(file) << nlohmann::json{{"frames", 3}, {"options", saved}}.dump();
  EXPECT_EQ(SlamOptions::fromFile(file).toJson(), saved);
  // Missing keys keep their defaults.
  EXPECT_EQ(SlamOptions::fromJson(nlohmann::json::object()).toJson(), SlamOptions{}.toJson());
  std::filesystem::remove(file);
}

TEST(SlamOptions, RefuseUnknownKeysAndInvalidValuesNamingThem) {
  try {
    SlamOptions::fromJson(nlohmann::json{{"tracker", {{"levels", 3}}}});
    FAIL() << "an unknown key was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tracker.levels"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SlamOptions::fromJson(nlohmann::json{{"optimiser", {{"bundle_window", -1}}}}),
               std::invalid_argument);
  EXPECT_THROW(SlamOptions::fromJson(nlohmann::json{{"queue_capacity", "eight"}}),
               std::invalid_argument);
  const auto file = std::filesystem::path(::testing::TempDir()) / "not_json.json";
  std::ofstream(file) << "{ not json";
  EXPECT_THROW(SlamOptions::fromFile(file), std::runtime_error);
  EXPECT_THROW(SlamOptions::fromFile(file.string() + ".missing"), std::runtime_error);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace semap::slam

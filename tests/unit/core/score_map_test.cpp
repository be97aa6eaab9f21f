// Score maps in .npy: round trip, and refusal of files that are not what they claim.
#include "core/score_map.h"

#include <gtest/gtest.h>

#include <fstream>

namespace semap {
namespace {
namespace fs = std::filesystem;

fs::path tempFile(const std::string& name) {
  return fs::temp_directory_path() / ("semap-" + std::to_string(::getpid()) + "-" + name);
}

TEST(ScoreMap, NpyRoundTripKeepsShapeAndBytes) {
  ScoreMap s(7, 5, 3);
  for (size_t i = 0; i < s.data.size(); ++i) s.data[i] = static_cast<uint8_t>(i * 37);
  const fs::path file = tempFile("scores.npy");
  saveNpy(s, file);
  const ScoreMap back = loadNpy(file);
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.classes, 3);
  EXPECT_EQ(back.data, s.data);
  // The header is what numpy writes: 64-byte aligned, the shape as (H, W, M).
  std::ifstream in(file, std::ios::binary);
  std::string head(128, '\0');
  in.read(head.data(), 128);
  EXPECT_NE(head.find("'shape': (5, 7, 3)"), std::string::npos);
  EXPECT_EQ(fs::file_size(file) - s.data.size(), 128u);
  fs::remove(file);
}

TEST(ScoreMap, ArgmaxPrefersTheLowerIndexOnTies) {
  ScoreMap s(1, 1, 4);
  s.data = {10, 200, 200, 3};
  EXPECT_EQ(s.argmax(0, 0), 1);
}

TEST(ScoreMap, RejectsOtherFiles) {
  const fs::path file = tempFile("bad.npy");
  std::ofstream(file) << "not numpy at all";
  EXPECT_THROW(loadNpy(file), std::runtime_error);
  ScoreMap s(4, 4, 2);
  saveNpy(s, file);
  fs::resize_file(file, fs::file_size(file) - 5);  // truncated data
  EXPECT_THROW(loadNpy(file), std::runtime_error);
  EXPECT_THROW(loadNpy(tempFile("missing.npy")), std::runtime_error);
  fs::remove(file);
}

}  // namespace
}  // namespace semap

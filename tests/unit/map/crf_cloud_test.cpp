// The CRF's input from a PLY table: checks, and positions made relative to the centroid.
#include "map/crf_cloud.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <limits>

#include "support/temp_dir.h"

namespace semap::map {
namespace {

PlyTable cloud(const Eigen::Vector3d& offset) {
  PlyTable t;
  t.properties = {
      {"x", "double"}, {"y", "double"}, {"z", "double"}, {"prob_0", "float"}, {"prob_1", "float"}};
  for (int i = 0; i < 40; ++i) {
    const double p = i < 20 ? 0.8 : 0.3;
    t.values.insert(t.values.end(), {offset.x() + 0.05 * (i % 7), offset.y() + 0.03 * (i / 7),
                                     offset.z() + 0.01 * i, p, 1 - p});
  }
  return t;
}

TEST(CrfCloud, AGeoreferencedCloudIsTheSameCloudAsAtTheOrigin) {
  // UTM-like coordinates: in float they keep 0.25 m, and the CRF's cell grid used to refuse
  // them (fuzzing found the single-point case first).
  const gpu::crf::CrfInput here = crfInputFromPly(cloud({0, 0, 0}), "here");
  const gpu::crf::CrfInput there = crfInputFromPly(cloud({512345.0, 4123456.0, 200.0}), "there");
  ASSERT_EQ(here.size(), there.size());
  for (size_t i = 0; i < here.size(); ++i)
    EXPECT_LT((here.position[i] - there.position[i]).norm(), 1e-6f) << i;
  gpu::crf::CrfOptions options;
  options = options.resolved(referenceScale(there));
  EXPECT_EQ(gpu::crf::meanField(there, options), gpu::crf::meanField(here, options));
}

TEST(CrfCloud, BadTablesAreRefusedWithTheReason) {
  auto error = [](PlyTable t) {
    try {
      crfInputFromPly(t, "in.ply");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  PlyTable t = cloud({0, 0, 0});
  t.values[0] = 1e39;  // beyond float
  EXPECT_NE(error(t).find("point 0 has a coordinate"), std::string::npos);
  t = cloud({0, 0, 0});
  t.values[3] = 0.9;  // row sums to 1.1
  EXPECT_NE(error(t).find("sum to"), std::string::npos);
  t.properties[4].name = "p1";
  EXPECT_NE(error(t).find("M >= 2"), std::string::npos);
  // Rows are converted on all cores; of two bad rows far apart, the first is named.
  t = cloud({0, 0, 0});
  const std::vector<double> row(t.values.begin(), t.values.begin() + 5);
  for (int i = 0; i < 100'000; ++i) t.values.insert(t.values.end(), row.begin(), row.end());
  t.values[5 * 90'000 + 3] = -0.5;
  t.values[5 * 30'000 + 4] = 2.0;
  EXPECT_NE(error(t).find("point 30000 has a probability outside"), std::string::npos) << error(t);
  // So is the centroid summed; of two bad coordinates, the first is named.
  t.values[5 * 80'000 + 1] = std::numeric_limits<double>::infinity();
  t.values[5 * 20'000 + 2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error(t).find("point 20000 has a coordinate"), std::string::npos) << error(t);
}

TEST(CrfCloud, AMappedFileGivesTheTablesInputAndErrors) {
  const test::TempDir dir("crf_cloud");
  PlyTable t = cloud({3, -2, 1});
  const std::filesystem::path file = dir.path() / "cloud.ply";
  writePly(file, t);
  const std::optional<MappedPly> mapped = MappedPly::open(file);
  ASSERT_TRUE(mapped.has_value());
  const gpu::crf::CrfInput from_map = crfInputFromPly(*mapped, "cloud.ply");
  const gpu::crf::CrfInput from_table = crfInputFromPly(readPly(file), "cloud.ply");
  EXPECT_EQ(from_map.classes, from_table.classes);
  EXPECT_EQ(from_map.position, from_table.position);
  EXPECT_EQ(from_map.normal, from_table.normal);
  EXPECT_EQ(from_map.probability, from_table.probability);
  t.values[5 * 7 + 3] = 0.9;  // row 7 sums to 1.1
  writePly(file, t);
  try {
    crfInputFromPly(*MappedPly::open(file), "cloud.ply");
    ADD_FAILURE() << "a bad row was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("probabilities of point 7 sum to"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace semap::map

// Class sets: the built-ins (the paper's nyu13 colours), JSON round trip, clear errors.
#include "core/class_set.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/camera.h"

namespace semap {
namespace {

TEST(ClassSet, BuiltinsHaveTheDocumentedClasses) {
  const ClassSet nyu = *builtinClassSet("nyu13");
  ASSERT_EQ(nyu.size(), 13u);
  EXPECT_EQ(nyu.classes[0].name, "bed");
  EXPECT_EQ(nyu.classes[12].name, "window");
  // bed 0.161, 0.416, 0.42 in the paper's table.
  EXPECT_EQ(nyu.classes[0].rgb, (std::array<uint8_t, 3>{41, 106, 107}));
  const ClassSet camvid = *builtinClassSet("camvid11");
  ASSERT_EQ(camvid.size(), 11u);
  EXPECT_EQ(camvid.index("road"), 3);
  EXPECT_TRUE(camvid.isVoid(11));
  EXPECT_TRUE(camvid.isVoid(ClassSet::kVoid));
  EXPECT_FALSE(camvid.isVoid(10));
  EXPECT_EQ(builtinClassSet("cityscapes19")->size(), 19u);
  EXPECT_FALSE(builtinClassSet("coco"));
  EXPECT_THROW(camvid.index("sofa"), std::invalid_argument);
}

TEST(ClassSet, JsonRoundTrip) {
  const ClassSet nyu = *builtinClassSet("nyu13");
  const ClassSet back = ClassSet::fromJson(nyu.toJson());
  EXPECT_EQ(back.name, nyu.name);
  ASSERT_EQ(back.size(), nyu.size());
  for (size_t i = 0; i < nyu.size(); ++i) {
    EXPECT_EQ(back.classes[i].name, nyu.classes[i].name);
    EXPECT_EQ(back.classes[i].rgb, nyu.classes[i].rgb);
  }
}

TEST(ClassSet, MalformedJsonIsRejectedWithTheField) {
  auto message = [](const nlohmann::json& j) {
    try {
      ClassSet::fromJson(j);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(nlohmann::json::array()).find("object"), std::string::npos);
  EXPECT_NE(message({{"name", "x"}}).find("classes"), std::string::npos);
  EXPECT_NE(message({{"name", "x"}, {"classes", nlohmann::json::array()}}).find("empty"),
            std::string::npos);
  EXPECT_NE(
      message({{"name", "x"}, {"classes", {{{"name", "a"}}, {{"name", "a"}}}}}).find("duplicate"),
      std::string::npos);
  EXPECT_NE(message({{"name", "x"}, {"classes", {{{"name", "a"}, {"color", {1, 2, 300}}}}}})
                .find("[0, 255]"),
            std::string::npos);
  // Fuzzing: a colour beyond int's range was converted with undefined behaviour; a name with
  // a line break broke the PLY header it is written into.
  EXPECT_NE(message({{"name", "x"}, {"classes", {{{"name", "a"}, {"color", {1, 2, 1e40}}}}}})
                .find("[0, 255]"),
            std::string::npos);
  EXPECT_NE(message({{"name", "x"}, {"classes", {{{"name", "a\nb"}}}}}).find("control character"),
            std::string::npos);
  EXPECT_THROW(loadClassSet("/no/such/classes.json"), std::invalid_argument);
}

TEST(PinholeCamera, FieldOfViewAndJson) {
  const PinholeCamera c = PinholeCamera::fromFieldOfView(640, 480, 90.0);
  EXPECT_NEAR(c.fx, 320.0, 1e-9);
  EXPECT_NEAR(c.cx, 319.5, 1e-12);
  const Eigen::Vector3d p(0.3, -0.2, 2.0);
  const Eigen::Vector2d uv = c.project(p);
  EXPECT_LT((c.unproject(uv.x(), uv.y(), 2.0) - p).norm(), 1e-12);
  const PinholeCamera back = PinholeCamera::fromJson(c.toJson());
  EXPECT_EQ(back.width, 640);
  EXPECT_DOUBLE_EQ(back.fx, c.fx);
  nlohmann::json bad = c.toJson();
  bad["fx"] = -1;
  EXPECT_THROW(PinholeCamera::fromJson(bad), std::invalid_argument);
  bad = c.toJson();
  bad.erase("cy");
  EXPECT_THROW(PinholeCamera::fromJson(bad), std::invalid_argument);
  // Fuzzing (fuzz/regressions/calibration/): a width beyond int's range was converted with
  // undefined behaviour; an integral float is a width.
  bad = c.toJson();
  bad["width"] = 3.2e48;
  EXPECT_THROW(PinholeCamera::fromJson(bad), std::invalid_argument);
  bad["width"] = 640.5;
  EXPECT_THROW(PinholeCamera::fromJson(bad), std::invalid_argument);
  bad["width"] = 640.0;
  EXPECT_EQ(PinholeCamera::fromJson(bad).width, 640);
}

}  // namespace
}  // namespace semap

// Class remapping and model manifests: the shipped ENet manifest loads, and every way a
// manifest can be wrong is reported with the file and the problem.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/paths.h"
#include "semantics/class_remap.h"
#include "semantics/model_manifest.h"
#include "support/shared_data.h"
#include "support/temp_dir.h"

namespace semap::semantics {
namespace {
namespace fs = std::filesystem;

TEST(ClassRemap, CityscapesOntoCamvidCoversEveryClass) {
  const ClassSet cityscapes = *builtinClassSet("cityscapes19");
  const ClassSet camvid = *builtinClassSet("camvid11");
  const ClassRemap remap(cityscapes, camvid, *builtinRemapTable("cityscapes19", "camvid11"));
  std::vector<bool> reached(camvid.size(), false);
  for (int t : remap.mapping()) {
    ASSERT_GE(t, 0);
    reached[t] = true;
  }
  for (size_t c = 0; c < camvid.size(); ++c) EXPECT_TRUE(reached[c]) << camvid.classes[c].name;
  EXPECT_EQ(remap.mapping()[cityscapes.index("truck")], camvid.index("car"));
  EXPECT_EQ(remap.mapping()[cityscapes.index("sidewalk")], camvid.index("pavement"));
}

TEST(ClassRemap, RejectsUnknownNamesAndMapsByName) {
  const ClassSet a{"a", {{"x", {}}, {"y", {}}, {"z", {}}}};
  const ClassSet b{"b", {{"z", {}}, {"x", {}}}};
  EXPECT_THROW(ClassRemap(a, b, {{"w", "x"}}), std::invalid_argument);
  EXPECT_THROW(ClassRemap(a, b, {{"x", "w"}}), std::invalid_argument);
  const ClassRemap same = ClassRemap::byName(a, b);
  EXPECT_EQ(same.mapping(), (std::vector<int>{1, -1, 0}));
}

class ManifestTest : public ::testing::Test {
 protected:
  void SetUp() override { std::ofstream(dir_ / "weights.onnx") << "not really a network"; }

  static nlohmann::json valid() {
    return {
        {"name", "tiny"},
        {"format", "onnx"},
        {"files", {{"model", "weights.onnx"}}},
        {"input", {{"width", 64}, {"height", 48}, {"scale", 1.0 / 255}, {"channel_order", "BGR"}}},
        {"class_set", "camvid11"},
        {"output_channels", {"sky", "building", "void-ish"}}};
  }

  std::string errorOf(const nlohmann::json& manifest) {
    const fs::path file = dir_ / "manifest.json";
    std::ofstream(file) << manifest.dump();
    try {
      loadManifest(file);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "no error";
  }

  test::TempDir dir_{"manifest"};
};

TEST_F(ManifestTest, ValidManifestLoads) {
  std::ofstream(dir_ / "manifest.json") << valid().dump();
  const ModelManifest m = loadManifest(dir_ / "manifest.json");
  EXPECT_EQ(m.name, "tiny");
  EXPECT_EQ(m.model_file, dir_ / "weights.onnx");
  EXPECT_FALSE(m.rgb);
  EXPECT_EQ(m.stddev[1], 1.0);
  // Channels outside the class set are dropped by the remap to the model's own set.
  const ClassRemap own = m.remapTo(m.class_set);
  EXPECT_EQ(own.mapping(), (std::vector<int>{0, 1, -1}));
  EXPECT_THROW(m.remapTo(*builtinClassSet("nyu13")), std::runtime_error);
}

TEST_F(ManifestTest, EveryMistakeIsNamed) {
  auto with = [](const char* key, nlohmann::json value) {
    nlohmann::json m = valid();
    m[key] = std::move(value);
    return m;
  };
  EXPECT_NE(errorOf(with("format", "keras")).find("unknown format 'keras'"), std::string::npos);
  EXPECT_NE(
      errorOf(with("files", {{"model", "missing.onnx"}})).find("file 'missing.onnx' not found"),
      std::string::npos);
  EXPECT_NE(errorOf(with("class_set", "coco")).find("unknown class set 'coco'"), std::string::npos);
  EXPECT_NE(errorOf(with("output_channels", {"cat", "dog"})).find("no output channel"),
            std::string::npos);
  EXPECT_NE(errorOf(with("format", "caffe")).find("need files.config"), std::string::npos);
  EXPECT_NE(errorOf(with("remap", {{"nyu13", {{"sky", "unicorn"}}}})).find("unicorn"),
            std::string::npos);
  nlohmann::json no_input = valid();
  no_input.erase("input");
  EXPECT_NE(errorOf(no_input).find("manifest.json"), std::string::npos);
  std::ofstream(dir_ / "manifest.json") << "{ not json";
  EXPECT_THROW(loadManifest(dir_ / "manifest.json"), std::runtime_error);
  EXPECT_THROW(findModel("no-such-model-anywhere"), std::runtime_error);
}

TEST(ShippedManifest, EnetFindsItsWeightsInShared) {
  const fs::path weights = sharedDataDir() / "models" / "enet-cityscapes" / "enet-model.net";
  SEMAP_REQUIRE_SHARED(weights, "ENet's weights");
  const ModelManifest m = findModel("enet-cityscapes");
  EXPECT_EQ(m.format, "torch");
  EXPECT_EQ(fs::canonical(m.model_file), fs::canonical(weights));
  EXPECT_EQ(m.output_channels.size(), 20u);
  EXPECT_EQ(m.remapTo(*builtinClassSet("camvid11")).target().name, "camvid11");
}

}  // namespace
}  // namespace semap::semantics

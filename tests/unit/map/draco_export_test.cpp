// The Draco export read back with Draco's own decoder: every point, its label and confidence
// attributes found by their metadata names, the class set in the cloud's metadata.
#include "map/draco_export.h"

#include <draco/compression/decode.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>

namespace semap::map {
namespace {

const draco::PointAttribute* named(const draco::PointCloud& pc, const std::string& name) {
  const draco::GeometryMetadata* metadata = pc.GetMetadata();
  if (metadata == nullptr) return nullptr;
  const draco::AttributeMetadata* a = metadata->GetAttributeMetadataByStringEntry("name", name);
  return a == nullptr ? nullptr : pc.GetAttributeByUniqueId(a->att_unique_id());
}

TEST(DracoExport, DecodesToTheSamePointsAndLabels) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  LabelledCloud c;
  std::map<std::pair<int, int>, int> pairs;  // (label, crf_label) counts
  int dynamic = 0;
  for (int i = 0; i < 5000; ++i) {
    c.position.emplace_back(u(rng), u(rng), u(rng));
    c.rgb.push_back({uint8_t(i), uint8_t(2 * i), uint8_t(3 * i)});
    c.label.push_back(static_cast<uint8_t>(i % 13));
    c.crf_label.push_back(static_cast<uint8_t>((i / 7) % 13));
    c.confidence.push_back(0.5f + 0.0001f * (i % 1000));
    c.crf_confidence.push_back(0.25f);
    c.dynamic.push_back(i % 9 == 0 ? 1 : 0);
    dynamic += c.dynamic.back();
    ++pairs[{c.label.back(), c.crf_label.back()}];
  }
  const ClassSet classes = loadClassSet("nyu13");
  const std::vector<char> bytes = encodeDraco(c, classes);
  EXPECT_LT(bytes.size(), c.size() * 17);  // smaller than the raw attributes

  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
  ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg_string();
  const draco::PointCloud& pc = *decoded.value();
  ASSERT_EQ(pc.num_points(), c.size());
  std::string set, names;
  ASSERT_TRUE(pc.GetMetadata()->GetEntryString("class_set", &set));
  ASSERT_TRUE(pc.GetMetadata()->GetEntryString("classes", &names));
  EXPECT_EQ(set, "nyu13");
  EXPECT_EQ(std::count(names.begin(), names.end(), ',') + 1, 13);
  const draco::PointAttribute* label = named(pc, "label");
  const draco::PointAttribute* crf_label = named(pc, "crf_label");
  const draco::PointAttribute* confidence = named(pc, "confidence");
  ASSERT_NE(label, nullptr);
  ASSERT_NE(crf_label, nullptr);
  ASSERT_NE(confidence, nullptr);
  ASSERT_NE(named(pc, "crf_confidence"), nullptr);
  const draco::PointAttribute* dynamic_flag = named(pc, "dynamic");
  ASSERT_NE(dynamic_flag, nullptr);
  // The encoder may reorder points: compare what travels together.
  std::map<std::pair<int, int>, int> decoded_pairs;
  int decoded_dynamic = 0;
  for (draco::PointIndex i(0); i < pc.num_points(); ++i) {
    uint8_t l = 0, k = 0, flag = 0;
    dynamic_flag->GetMappedValue(i, &flag);
    decoded_dynamic += flag;
    float conf = 0;
    label->GetMappedValue(i, &l);
    crf_label->GetMappedValue(i, &k);
    confidence->GetMappedValue(i, &conf);
    ASSERT_GE(conf, 0.5f);
    ASSERT_LT(conf, 0.6f);
    ++decoded_pairs[{l, k}];
  }
  EXPECT_EQ(decoded_pairs, pairs);
  EXPECT_EQ(decoded_dynamic, dynamic);
}

TEST(DracoExport, RefusesRaggedClouds) {
  LabelledCloud c;
  c.position.resize(3);
  EXPECT_THROW(encodeDraco(c, loadClassSet("nyu13")), std::invalid_argument);
  // An empty map (a session stopped before its first keyframe): an error, not a crash.
  EXPECT_THROW(encodeDraco(LabelledCloud{}, loadClassSet("nyu13")), std::invalid_argument);
}

}  // namespace
}  // namespace semap::map

// Mapping options as JSON (pipeline/mapping_options.h, core/json_fields.h): every field is
// written and read back, and a bad file is refused naming the key.
#include "pipeline/mapping_options.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "core/json_fields.h"

namespace semap::pipeline {
namespace {

// Every leaf of `json` changed to another value of its kind (an enum's name to the next one
// the options accept), so that a field that is written but not read shows.
nlohmann::json changed(const nlohmann::json& json, const std::string& key) {
  if (json.is_object()) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [k, v] : json.items()) out[k] = changed(v, k);
    return out;
  }
  if (json.is_array()) {
    nlohmann::json out = json;
    if (out.empty()) return nlohmann::json::array({nlohmann::json::array({1.5})});
    for (auto& v : out) v = changed(v, key);
    return out;
  }
  if (json.is_boolean()) return !json.get<bool>();
  if (json.is_number_unsigned()) return json.get<uint64_t>() + 1;
  if (json.is_number_integer()) return json.get<int64_t>() + 1;
  if (json.is_number_float()) return json.get<double>() * 2 + 0.25;
  // Strings: enums get another of their names, the rest any text.
  if (key == "crf") return json == "final" ? "off" : "final";
  if (key == "periodic_crf_scope") return json == "changed" ? "whole" : "changed";
  if (key == "crf_path" || key == "fusion_path") return json == "auto" ? "cpu" : "auto";
  if (key == "normalisation") return json == "mean" ? "symmetric" : "mean";
  if (key == "neighbour_sampling") return json == "stratified" ? "strongest" : "stratified";
  return json.get<std::string>() + "-x";
}

TEST(MappingOptions, EveryFieldIsWrittenAndReadBack) {
  const nlohmann::json defaults = MappingOptions{}.toJson();
  const nlohmann::json other = changed(defaults, "");
  ASSERT_NE(other, defaults);
  MappingOptions read;
  json_fields::fromJson(other, read);  // no validation: the changed values need not make sense
  EXPECT_EQ(read.toJson(), other);
}

TEST(MappingOptions, MissingKeysKeepTheirDefaults) {
  const MappingOptions o =
      MappingOptions::fromJson({{"crf_every", 3}, {"run", {{"slam", {{"seed", 7}}}}}});
  EXPECT_EQ(o.crf_every, 3);
  EXPECT_EQ(o.run.slam.seed, 7u);
  nlohmann::json expected = MappingOptions{}.toJson();
  expected["crf_every"] = 3;
  expected["run"]["slam"]["seed"] = 7;
  EXPECT_EQ(o.toJson(), expected);
}

TEST(MappingOptions, FloatsAreWrittenAsTheirShortestDecimal) {
  const nlohmann::json j = MappingOptions{}.toJson();
  EXPECT_EQ(j["points"]["max_relative_std"].dump(), "0.1");
  EXPECT_EQ(j["run"]["slam"]["ok_quality"].dump(), "0.6");
  MappingOptions o;
  json_fields::fromJson(j, o);
  EXPECT_EQ(o.points.max_relative_std, 0.1f);
}

std::string errorOf(const nlohmann::json& json) {
  try {
    MappingOptions::fromJson(json);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(MappingOptions, ABadFileIsRefusedNamingTheKey) {
  EXPECT_EQ(errorOf({{"run", {{"slam", {{"trackr", 1}}}}}}), "run.slam.trackr: unknown option");
  EXPECT_EQ(errorOf({{"motion", {{"sigmas", "three"}}}}), "motion.sigmas: expected a number");
  EXPECT_EQ(errorOf({{"crf_every", 2.5}}), "crf_every: expected an integer");
  EXPECT_EQ(errorOf({{"run", {{"slam", {{"depth", {{"blacklist_after", 300}}}}}}}}),
            "run.slam.depth.blacklist_after: integer out of range");
  EXPECT_EQ(errorOf({{"run", {{"slam", {{"seed", -1}}}}}}), "run.slam.seed: integer out of range");
  EXPECT_EQ(errorOf({{"crf", "sometimes"}}), "crf: expected one of final, periodic, off");
  EXPECT_EQ(errorOf({{"run", {{"slam", {{"tracker", {{"max_iterations", {1, 2}}}}}}}}}),
            "run.slam.tracker.max_iterations: expected an array of 5");
  EXPECT_EQ(errorOf({{"simulated", 1}}), "simulated: expected true or false");
  EXPECT_EQ(errorOf(nlohmann::json::array()), "options: expected a JSON object");
  // Values are checked by each struct's own validation.
  EXPECT_NE(errorOf({{"run", {{"slam", {{"ok_quality", 2.0}}}}}}).find("qualities"),
            std::string::npos);
  EXPECT_NE(errorOf({{"crf_every", 0}}).find("crf_every"), std::string::npos);
}

TEST(MappingOptions, TheCrfKeysSpeltTheOldWayStillRead) {
  const MappingOptions o = MappingOptions::fromJson({{"crf_options",
                                                      {{"normalization", "symmetric"},
                                                       {"max_neighbors", 16},
                                                       {"neighbor_sampling", "strongest"}}}});
  EXPECT_EQ(o.crf_options.normalisation, gpu::crf::Normalisation::Symmetric);
  EXPECT_EQ(o.crf_options.max_neighbours, 16);
  EXPECT_EQ(o.crf_options.neighbour_sampling, gpu::crf::NeighbourSampling::Strongest);
  EXPECT_EQ(gpu::crf::CrfOptions::fromJson({{"normalization", "none"}}).normalisation,
            gpu::crf::Normalisation::None);
  EXPECT_EQ(errorOf({{"crf_options", {{"normalization", "none"}, {"normalisation", "mean"}}}}),
            "crf_options.normalization: given with its new name normalisation");
  // Written with the one spelling.
  EXPECT_TRUE(o.toJson()["crf_options"].contains("max_neighbours"));
  EXPECT_FALSE(o.toJson()["crf_options"].contains("max_neighbors"));
}

}  // namespace
}  // namespace semap::pipeline

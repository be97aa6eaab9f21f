// CRF options (`semap crf --options FILE.json`, the server's crf settings): options that
// validate survive their own JSON and give the C++ reference CRF finite marginals summing
// to 1 on a small labelled cloud.
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "crf_check.h"
#include "fuzz_check.h"
#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"

using namespace semap;

namespace {

// A small cloud with uneven probabilities, the same for every input: two planes, three
// classes, normals along the planes' axes.
gpu::crf::CrfInput smallCloud(int classes) {
  gpu::crf::CrfInput in;
  in.classes = classes;
  std::mt19937 random(7);
  std::uniform_real_distribution<float> unit(0.f, 1.f);
  for (int i = 0; i < 48; ++i) {
    const bool floor = i % 2 == 0;
    in.position.emplace_back(unit(random), floor ? 0.f : unit(random), floor ? unit(random) : 1.f);
    in.normal.emplace_back(0.f, floor ? 1.f : 0.f, floor ? 0.f : -1.f);
    std::vector<float> p(static_cast<size_t>(classes));
    float sum = 0;
    for (float& v : p) sum += v = 0.05f + unit(random);
    for (float v : p) in.probability.push_back(v / sum);
  }
  return in;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json json = nlohmann::json::parse(fuzz::text(data, size), nullptr, false);
  if (json.is_discarded()) return 0;
  gpu::crf::CrfOptions options;
  try {
    options = gpu::crf::CrfOptions::fromJson(json);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const int classes = options.compat.empty() ? 3 : static_cast<int>(options.compat.size());
  try {
    options.validate(classes);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz::check(gpu::crf::CrfOptions::fromJson(options.toJson()).toJson() == options.toJson(),
              "CRF options round trip changed them");
  if (classes > 64) return 0;  // `semap crf` refuses clouds with more classes
  // Many iterations only cost time per input.
  options.iterations = std::min(options.iterations, 8);

  const gpu::crf::CrfInput cloud = smallCloud(classes);
  options = options.resolved(1.0);  // the cloud spans about one unit
  fuzz::checkReferenceCrf(cloud, options);
  return 0;
}

#include "gpu/crf/crf_options.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "core/json_number.h"

namespace semap::gpu::crf {
namespace {

// Default bandwidths as fractions of the reference scale (median depth): in a room seen from
// 3 m, 0.2 m for the smoothness kernel and 0.3 m for the semantic one, wider than the blobs a
// CNN gets wrong together.
constexpr double kThetaPnRelative = 0.07;
constexpr double kThetaPsRelative = 0.10;

const char* normalizationName(Normalization n) {
  switch (n) {
    case Normalization::None:
      return "none";
    case Normalization::Symmetric:
      return "symmetric";
    case Normalization::After:
      return "after";
    case Normalization::Mean:
      return "mean";
  }
  return "?";
}

void positive(double value, const char* name) {
  if (!(value > 0) || !std::isfinite(value))
    throw std::invalid_argument(std::string("crf options: ") + name + " must be positive");
}

}  // namespace

void CrfOptions::validate(int classes) const {
  if (iterations < 0 || iterations > 1000)
    throw std::invalid_argument("crf options: iterations must be in [0, 1000]");
  if (!(w1 >= 0) || !(w2 >= 0)) throw std::invalid_argument("crf options: w1 and w2 must be >= 0");
  if (!(theta_pn >= 0) || !(theta_ps >= 0))
    throw std::invalid_argument("crf options: theta_pn, theta_ps must be >= 0");
  positive(theta_n, "theta_n");
  positive(theta_s, "theta_s");
  if (!(radius_sigmas >= 0)) throw std::invalid_argument("crf options: radius_sigmas must be >= 0");
  if (max_neighbors < 0 || max_neighbors > 1024)
    throw std::invalid_argument("crf options: max_neighbors must be in [0, 1024]");
  if (!compat.empty()) {
    if (static_cast<int>(compat.size()) != classes)
      throw std::invalid_argument("crf options: compat must be " + std::to_string(classes) + " x " +
                                  std::to_string(classes));
    for (size_t a = 0; a < compat.size(); ++a)
      if (static_cast<int>(compat[a].size()) != classes)
        throw std::invalid_argument("crf options: compat row " + std::to_string(a) + " has " +
                                    std::to_string(compat[a].size()) + " entries");
    for (size_t a = 0; a < compat.size(); ++a) {
      for (size_t b = 0; b < compat.size(); ++b)
        if (!std::isfinite(compat[a][b]) || compat[a][b] != compat[b][a])
          throw std::invalid_argument("crf options: compat must be finite and symmetric");
    }
  }
}

CrfOptions CrfOptions::resolved(double scale) const {
  CrfOptions o = *this;
  if (o.theta_pn == 0) o.theta_pn = kThetaPnRelative * scale;
  if (o.theta_ps == 0) o.theta_ps = kThetaPsRelative * scale;
  positive(o.theta_pn, "theta_pn (resolved)");
  positive(o.theta_ps, "theta_ps (resolved)");
  return o;
}

nlohmann::json CrfOptions::toJson() const {
  nlohmann::json j = {
      {"iterations", iterations},
      {"w1", w1},
      {"theta_pn", theta_pn},
      {"theta_n", theta_n},
      {"w2", w2},
      {"theta_ps", theta_ps},
      {"theta_s", theta_s},
      {"radius_sigmas", radius_sigmas},
      {"max_neighbors", max_neighbors},
      {"normalization", normalizationName(normalization)},
      {"neighbor_sampling",
       neighbor_sampling == NeighborSampling::Stratified ? "stratified" : "strongest"}};
  if (!compat.empty()) j["compat"] = compat;
  return j;
}

CrfOptions CrfOptions::fromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("crf options: expected a JSON object");
  static const std::set<std::string> known = {"iterations",
                                              "w1",
                                              "theta_pn",
                                              "theta_n",
                                              "w2",
                                              "theta_ps",
                                              "theta_s",
                                              "compat",
                                              "radius_sigmas",
                                              "max_neighbors",
                                              "normalization",
                                              "neighbor_sampling"};
  for (const auto& [key, value] : j.items())
    if (!known.contains(key)) throw std::invalid_argument("crf options: unknown key '" + key + "'");
  CrfOptions o;
  try {
    auto integer = [&](const std::string& key, int fallback) {
      return j.contains(key) ? jsonInt(j[key], "crf options: " + key) : fallback;
    };
    o.iterations = integer("iterations", o.iterations);
    o.w1 = j.value("w1", o.w1);
    o.theta_pn = j.value("theta_pn", o.theta_pn);
    o.theta_n = j.value("theta_n", o.theta_n);
    o.w2 = j.value("w2", o.w2);
    o.theta_ps = j.value("theta_ps", o.theta_ps);
    o.theta_s = j.value("theta_s", o.theta_s);
    o.radius_sigmas = j.value("radius_sigmas", o.radius_sigmas);
    o.max_neighbors = integer("max_neighbors", o.max_neighbors);
    if (j.contains("compat") && !j["compat"].is_null())
      o.compat = j["compat"].get<std::vector<std::vector<double>>>();
    const std::string sampling = j.value("neighbor_sampling", std::string("stratified"));
    if (sampling == "strongest")
      o.neighbor_sampling = NeighborSampling::Strongest;
    else if (sampling == "stratified")
      o.neighbor_sampling = NeighborSampling::Stratified;
    else
      throw std::invalid_argument("crf options: neighbor_sampling must be strongest or stratified");
    const std::string n = j.value("normalization", std::string("mean"));
    if (n == "none")
      o.normalization = Normalization::None;
    else if (n == "symmetric")
      o.normalization = Normalization::Symmetric;
    else if (n == "after")
      o.normalization = Normalization::After;
    else if (n == "mean")
      o.normalization = Normalization::Mean;
    else
      throw std::invalid_argument(
          "crf options: normalization must be none, symmetric, after or mean");
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("crf options: ") + e.what());
  }
  return o;
}

CrfOptions CrfOptions::fromFile(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file);
  try {
    return fromJson(nlohmann::json::parse(in));
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(file + ": " + e.what());
  }
}

}  // namespace semap::gpu::crf

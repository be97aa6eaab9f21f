#include "gpu/crf/crf_options.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/json_fields.h"

namespace semap::gpu::crf {
namespace {

// Default bandwidths as fractions of the reference scale (median depth): in a room seen from
// 3 m, 0.2 m for the smoothness kernel and 0.3 m for the semantic one, wider than the blobs a
// CNN gets wrong together.
constexpr double kThetaPnRelative = 0.07;
constexpr double kThetaPsRelative = 0.10;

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
  if (max_neighbours < 0 || max_neighbours > 1024)
    throw std::invalid_argument("crf options: max_neighbours must be in [0, 1024]");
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
  nlohmann::json j = json_fields::toJson(*this);
  if (compat.empty()) j.erase("compat");  // Potts, as files written by hand say it
  return j;
}

CrfOptions CrfOptions::fromJson(const nlohmann::json& j) {
  CrfOptions o;
  nlohmann::json copy = j;
  if (copy.is_object() && copy.contains("compat") && copy["compat"].is_null()) copy.erase("compat");
  json_fields::fromJson(copy, o, "crf options");
  return o;
}

CrfOptions CrfOptions::fromFile(const std::string& file) {
  return json_fields::fromFile(file, [](const nlohmann::json& json) { return fromJson(json); });
}

}  // namespace semap::gpu::crf

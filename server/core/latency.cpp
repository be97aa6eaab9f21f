#include "core/latency.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>
#include <stdexcept>

namespace semap {

double LatencySamples::total() const {
  return std::accumulate(samples_.begin(), samples_.end(), 0.0);
}

double LatencySamples::mean() const {
  return samples_.empty() ? 0.0 : total() / static_cast<double>(samples_.size());
}

double LatencySamples::percentile(double p) const {
  if (!(p >= 0 && p <= 100)) throw std::invalid_argument("percentile: p must be in [0, 100]");
  if (samples_.empty()) return 0.0;
  std::vector<double> sorted = samples_;
  std::sort(sorted.begin(), sorted.end());
  const auto rank = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(sorted.size())));
  return sorted[std::max<size_t>(rank, 1) - 1];
}

nlohmann::json LatencySamples::toJson() const {
  return {{"count", count()},         {"mean_ms", mean()},        {"p50_ms", percentile(50)},
          {"p90_ms", percentile(90)}, {"p99_ms", percentile(99)}, {"max_ms", percentile(100)}};
}

}  // namespace semap

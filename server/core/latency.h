// Durations of one pipeline stage, one sample per item (a keyframe, a CRF run), summarised
// for reports: count, mean and nearest-rank percentiles.
#pragma once

#include <chrono>
#include <nlohmann/json_fwd.hpp>
#include <vector>

namespace semap {

inline double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

class LatencySamples {
 public:
  void add(double milliseconds) { samples_.push_back(milliseconds); }
  size_t count() const { return samples_.size(); }
  double total() const;
  double mean() const;  // 0 without samples
  // The smallest sample with at least p % of the samples at or below it (p in [0, 100]);
  // 0 without samples.
  double percentile(double p) const;
  // {"count", "mean_ms", "p50_ms", "p90_ms", "p99_ms", "max_ms"}
  nlohmann::json toJson() const;

 private:
  std::vector<double> samples_;
};

}  // namespace semap

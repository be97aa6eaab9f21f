// The median of a sample: its middle value, the upper one of the two for an even count (no
// averaging, so it is a value of the sample); 0 for an empty one.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace semap {

inline double median(std::vector<double> values) {
  if (values.empty()) return 0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace semap

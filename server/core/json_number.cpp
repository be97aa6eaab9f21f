#include "core/json_number.h"

#include <cmath>
#include <stdexcept>

namespace semap {

int jsonInt(const nlohmann::json& value, std::string_view field, int min, int max) {
  auto fail = [&] {
    // Appended piece by piece: GCC 12 at -O3 warns falsely (-Wrestrict) on "[" + string.
    std::string message(field);
    message.append(" must be an integer in [")
        .append(std::to_string(min))
        .append(", ")
        .append(std::to_string(max))
        .append("]");
    throw std::invalid_argument(message);
  };
  if (value.is_number_unsigned()) {  // beyond int64's range possibly
    const uint64_t v = value.get<uint64_t>();
    if (v > static_cast<uint64_t>(INT_MAX) || static_cast<int>(v) < min ||
        static_cast<int>(v) > max)
      fail();
    return static_cast<int>(v);
  }
  if (value.is_number_integer()) {
    const int64_t v = value.get<int64_t>();
    if (v < min || v > max) fail();
    return static_cast<int>(v);
  }
  if (value.is_number_float()) {
    const double v = value.get<double>();
    if (!(v >= min && v <= max) || v != std::floor(v)) fail();
    return static_cast<int>(v);
  }
  fail();
  return 0;  // not reached
}

int jsonIntOr(const nlohmann::json& object, const std::string& key, int fallback, int min,
              int max) {
  const auto it = object.find(key);
  return it == object.end() ? fallback : jsonInt(*it, key, min, max);
}

}  // namespace semap

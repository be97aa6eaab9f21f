// Integers from JSON that came from outside (calibration, manifests, options). nlohmann's
// get<int>() converts a float or an integer beyond int's range with a cast whose result is
// undefined, so every such field goes through these, which check first.
#pragma once

#include <climits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace semap {

// `value` as an int in [min, max]: an integer, or a float with an integral value ("640.0").
// Throws std::invalid_argument naming `field` otherwise.
int jsonInt(const nlohmann::json& value, std::string_view field, int min = INT_MIN,
            int max = INT_MAX);

// object[key] through jsonInt, or `fallback` when the key is absent.
int jsonIntOr(const nlohmann::json& object, const std::string& key, int fallback, int min = INT_MIN,
              int max = INT_MAX);

}  // namespace semap

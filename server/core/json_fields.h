// JSON for options structs from one list of their fields, so that saving and loading cannot
// drift apart and a run can be repeated from the options it wrote. A struct opts in with
//
//   template <class Self, class Visit> static void fields(Self& self, Visit&& visit) {
//     visit("radius", self.radius);
//     visit("mode", self.mode, kModeNames);  // an enum, with its names
//   }
//
// (Self is the struct, const or not: the one list serves both directions). A struct whose keys
// were renamed keeps reading the old ones with
//
//   static constexpr std::array<std::pair<const char*, const char*>, 1> kJsonAliases{
//       {{"old_key", "new_key"}}};
//
// Fields may be
// numbers, bools, strings, paths, std::arrays and vectors of numbers, enums with a name table,
// and structs that list their own fields. toJson writes every field. fromJson starts from the
// values already there (the defaults), takes the keys present, and throws
// std::invalid_argument naming the key's path for an unknown key, a value of the wrong type or
// an integer out of its type's range. Validation of values is each struct's own.
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <concepts>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace semap::json_fields {

template <class T>
concept HasFields = requires(T& t) {
  T::fields(t, [](const char*, auto&, auto&&...) {});
};

template <HasFields T>
nlohmann::json toJson(const T& object);
template <HasFields T>
void fromJson(const nlohmann::json& json, T& object, const std::string& path = "");

namespace detail {

[[noreturn]] inline void fail(const std::string& path, const std::string& what) {
  throw std::invalid_argument((path.empty() ? std::string("options") : path) + ": " + what);
}

// A float as the shortest decimal that reads back as the same float ("0.1", not
// "0.10000000149011612"), so that saved options stay readable and load back exactly.
inline double shortestDouble(float value) {
  if (!std::isfinite(value)) return value;
  std::array<char, 32> text{};
  const auto end = std::to_chars(text.data(), text.data() + text.size(), value).ptr;
  double decimal = value;
  std::from_chars(text.data(), end, decimal);  // not stod: that one follows the locale
  return decimal;
}

template <class T>
nlohmann::json write(const T& value) {
  if constexpr (HasFields<T>)
    return toJson(value);
  else if constexpr (std::is_same_v<T, float>)
    return shortestDouble(value);
  else if constexpr (std::is_same_v<T, std::filesystem::path>)
    return value.string();
  else if constexpr (requires {
                       value.size();
                       typename T::value_type;
                     } &&
                     !std::is_same_v<T, std::string>) {
    nlohmann::json array = nlohmann::json::array();
    for (const auto& element : value) array.push_back(write(element));
    return array;
  } else
    return value;
}

template <class T>
void read(const nlohmann::json& json, T& value, const std::string& path) {
  if constexpr (HasFields<T>) {
    fromJson(json, value, path);
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!json.is_boolean()) fail(path, "expected true or false");
    value = json.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!json.is_number_integer()) fail(path, "expected an integer");
    const bool fits =
        json.is_number_unsigned()
            ? json.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<T>::max())
            : json.get<int64_t>() >= static_cast<int64_t>(std::numeric_limits<T>::min()) &&
                  json.get<int64_t>() <= static_cast<int64_t>(std::numeric_limits<T>::max());
    if (!fits) fail(path, "integer out of range");
    value = static_cast<T>(json.is_number_unsigned() ? json.get<uint64_t>() : json.get<int64_t>());
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!json.is_number()) fail(path, "expected a number");
    value = static_cast<T>(json.get<double>());
  } else if constexpr (std::is_same_v<T, std::string> || std::is_same_v<T, std::filesystem::path>) {
    if (!json.is_string()) fail(path, "expected a string");
    value = json.get<std::string>();
  } else if constexpr (requires { std::tuple_size<T>::value; }) {
    if (!json.is_array() || json.size() != std::tuple_size<T>::value)
      fail(path, "expected an array of " + std::to_string(std::tuple_size<T>::value));
    for (size_t i = 0; i < value.size(); ++i)
      read(json[i], value[i], path + "[" + std::to_string(i) + "]");
  } else {
    static_assert(
        requires { value.push_back(typename T::value_type{}); }, "unsupported field type");
    if (!json.is_array()) fail(path, "expected an array");
    value.assign(json.size(), typename T::value_type{});
    for (size_t i = 0; i < json.size(); ++i)
      read(json[i], value[i], path + "[" + std::to_string(i) + "]");
  }
}

template <class E, class Names>
const char* nameOf(E value, const Names& names, const char* key) {
  for (const auto& [e, name] : names)
    if (e == value) return name;
  throw std::logic_error(std::string("options: ") + key + " has no name for its value");
}

template <class E, class Names>
void readEnum(const nlohmann::json& json, E& value, const Names& names, const std::string& path) {
  std::string choices;
  for (const auto& [e, name] : names) {
    if (json.is_string() && json.get<std::string>() == name) {
      value = e;
      return;
    }
    choices += (choices.empty() ? "" : ", ") + std::string(name);
  }
  fail(path, "expected one of " + choices);
}

inline std::string child(const std::string& path, const char* key) {
  return path.empty() ? std::string(key) : path + "." + key;
}

}  // namespace detail

template <HasFields T>
nlohmann::json toJson(const T& object) {
  nlohmann::json json = nlohmann::json::object();
  T::fields(object, [&](const char* key, const auto& value, auto&&... names) {
    if constexpr (sizeof...(names) == 0)
      json[key] = detail::write(value);
    else
      json[key] = detail::nameOf(value, names..., key);
  });
  return json;
}

template <HasFields T>
void fromJson(const nlohmann::json& given, T& object, const std::string& path) {
  if (!given.is_object()) detail::fail(path, "expected a JSON object");
  nlohmann::json renamed;
  if constexpr (requires { T::kJsonAliases; }) {
    renamed = given;
    for (const auto& [old_key, new_key] : T::kJsonAliases) {
      if (!renamed.contains(old_key)) continue;
      if (renamed.contains(new_key))
        detail::fail(detail::child(path, old_key),
                     std::string("given with its new name ") + new_key);
      renamed[new_key] = renamed[old_key];
      renamed.erase(old_key);
    }
  }
  const nlohmann::json& json = renamed.is_null() ? given : renamed;
  size_t known = 0;
  T::fields(object, [&](const char* key, auto& value, auto&&... names) {
    const auto it = json.find(key);
    if (it == json.end()) return;
    ++known;
    if constexpr (sizeof...(names) == 0)
      detail::read(*it, value, detail::child(path, key));
    else
      detail::readEnum(*it, value, names..., detail::child(path, key));
  });
  if (known == json.size()) return;
  for (auto it = json.begin(); it != json.end(); ++it) {
    const std::string& key = it.key();
    bool listed = false;
    T::fields(object, [&](const char* name, auto&, auto&&...) { listed = listed || key == name; });
    if (!listed) detail::fail(detail::child(path, key.c_str()), "unknown option");
  }
}

// A struct read from `json` over its defaults (missing keys keep them), then checked by its
// validate(): the body of an options struct's fromJson.
template <HasFields T>
T validatedFromJson(const nlohmann::json& json) {
  T object;
  fromJson(json, object);
  object.validate();
  return object;
}

// `parse(json)` on the JSON document in `file`, for a struct's fromFile. What it throws (the
// file unreadable, not JSON, an option refused) comes back as std::runtime_error naming the
// file.
template <class Parse>
auto fromFile(const std::filesystem::path& file, Parse parse) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  try {
    return parse(nlohmann::json::parse(in));
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
}

// `parse` on the options in `file`: the document itself, or a run's report.json holding them
// under "options" (so that a run can be repeated from its report).
template <class Parse>
auto fromOptionsOrReportFile(const std::filesystem::path& file, Parse parse) {
  return fromFile(file, [&parse](const nlohmann::json& json) {
    const bool report = json.is_object() && json.contains("options") && json["options"].is_object();
    return parse(report ? json["options"] : json);
  });
}

}  // namespace semap::json_fields

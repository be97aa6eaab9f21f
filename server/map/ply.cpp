#include "map/ply.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace semap::map {
namespace {

static_assert(std::endian::native == std::endian::little,
              "binary PLY I/O assumes a little-endian host");

// Canonical type name and size.
const std::map<std::string, std::pair<std::string, int>>& types() {
  static const std::map<std::string, std::pair<std::string, int>> t = {
      {"char", {"char", 1}},     {"int8", {"char", 1}},     {"uchar", {"uchar", 1}},
      {"uint8", {"uchar", 1}},   {"short", {"short", 2}},   {"int16", {"short", 2}},
      {"ushort", {"ushort", 2}}, {"uint16", {"ushort", 2}}, {"int", {"int", 4}},
      {"int32", {"int", 4}},     {"uint", {"uint", 4}},     {"uint32", {"uint", 4}},
      {"float", {"float", 4}},   {"float32", {"float", 4}}, {"double", {"double", 8}},
      {"float64", {"double", 8}}};
  return t;
}

template <typename T>
T readScalar(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

double decode(const std::string& type, const char* p) {
  if (type == "char") return readScalar<int8_t>(p);
  if (type == "uchar") return readScalar<uint8_t>(p);
  if (type == "short") return readScalar<int16_t>(p);
  if (type == "ushort") return readScalar<uint16_t>(p);
  if (type == "int") return readScalar<int32_t>(p);
  if (type == "uint") return readScalar<uint32_t>(p);
  if (type == "float") return readScalar<float>(p);
  return readScalar<double>(p);
}

template <typename T>
void put(std::string& out, T v) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &v, sizeof(T));
  out.append(bytes, sizeof(T));
}

template <typename T>
std::optional<double> fitInteger(double v) {
  if (!(v >= std::numeric_limits<T>::min() && v <= std::numeric_limits<T>::max())) return {};
  if (v != std::floor(v)) return {};
  return v;
}

// `v` as a value of `type` holds it: exactly for the integer types (NaN, fractions and
// values out of range do not fit), rounded to the nearest float for "float". Keeps what is
// read equal to what is written back.
std::optional<double> fitType(const std::string& type, double v) {
  if (type == "char") return fitInteger<int8_t>(v);
  if (type == "uchar") return fitInteger<uint8_t>(v);
  if (type == "short") return fitInteger<int16_t>(v);
  if (type == "ushort") return fitInteger<uint16_t>(v);
  if (type == "int") return fitInteger<int32_t>(v);
  if (type == "uint") return fitInteger<uint32_t>(v);
  if (type == "float") {
    if (std::isfinite(v) && std::abs(v) > std::numeric_limits<float>::max()) return {};
    return static_cast<double>(static_cast<float>(v));
  }
  return v;
}

// Appends `v` as `type`; `v` must fit (see fitType).
void encode(std::string& out, const std::string& type, double v) {
  if (type == "char")
    put(out, static_cast<int8_t>(v));
  else if (type == "uchar")
    put(out, static_cast<uint8_t>(v));
  else if (type == "short")
    put(out, static_cast<int16_t>(v));
  else if (type == "ushort")
    put(out, static_cast<uint16_t>(v));
  else if (type == "int")
    put(out, static_cast<int32_t>(v));
  else if (type == "uint")
    put(out, static_cast<uint32_t>(v));
  else if (type == "float")
    put(out, static_cast<float>(v));
  else
    put(out, v);
}

// Vertices are read into a table grown as they arrive, so a header that claims billions of
// vertices in a short file fails on the missing data instead of allocating for them first.
constexpr size_t kMaxReservedValues = size_t{1} << 20;

}  // namespace

std::optional<size_t> PlyTable::column(const std::string& name) const {
  for (size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == name) return i;
  return std::nullopt;
}

void PlyTable::addColumn(PlyProperty property, const std::vector<double>& column_values) {
  const size_t n = rows(), width = properties.size();
  if (width > 0 && column_values.size() != n)
    throw std::invalid_argument("ply: column length differs from rows");
  std::vector<double> widened;
  widened.reserve(column_values.size() * (width + 1));
  for (size_t r = 0; r < column_values.size(); ++r) {
    for (size_t c = 0; c < width; ++c) widened.push_back(values[r * width + c]);
    widened.push_back(column_values[r]);
  }
  properties.push_back(std::move(property));
  values = std::move(widened);
}

PlyTable readPly(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  return readPly(in, file.string());
}

PlyTable readPly(std::istream& in, const std::string& source) {
  auto fail = [&](const std::string& what) { throw std::runtime_error(source + ": " + what); };
  std::string line;
  std::getline(in, line);
  if (line != "ply" && line != "ply\r") fail("not a PLY file");
  PlyTable table;
  std::string format;
  size_t vertices = 0;
  bool in_vertex = false, seen_vertex = false;
  while (std::getline(in, line)) {
    while (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "end_header") break;
    if (word == "format") {
      words >> format;
    } else if (word == "comment" || word == "obj_info") {
      const size_t text = line.find_first_not_of(' ', line.find(word) + word.size());
      table.comments.push_back(text == std::string::npos ? "" : line.substr(text));
    } else if (word == "element") {
      std::string name;
      size_t count = 0;
      if (!(words >> name >> count)) fail("bad element line '" + line + "'");
      if (name == "vertex") {
        if (seen_vertex) fail("two vertex elements");
        seen_vertex = in_vertex = true;
        vertices = count;
      } else {
        in_vertex = false;
        if (count > 0 && !seen_vertex)
          fail("element '" + name + "' before the vertices is not supported");
      }
    } else if (word == "property") {
      std::string type, name;
      words >> type >> name;
      if (!in_vertex) continue;  // another element's (faces after the vertices): not read
      if (type == "list") fail("list properties are not supported (point clouds only)");
      const auto t = types().find(type);
      if (t == types().end()) fail("unknown property type '" + type + "'");
      if (name.empty()) fail("a property without a name");
      table.properties.push_back({name, t->second.first});
    } else if (!word.empty()) {
      fail("unexpected header line '" + line + "'");
    }
  }
  if (!in) fail("header has no end_header");
  if (!seen_vertex || table.properties.empty()) fail("no vertex element with properties");
  const size_t width = table.properties.size();
  if (vertices > (size_t{1} << 31) / width) fail("implausibly many vertices");
  const size_t total = vertices * width;
  table.values.reserve(std::min(total, kMaxReservedValues));
  if (format == "ascii") {
    for (size_t i = 0; i < total; ++i) {
      double v;
      if (!(in >> v))
        fail("ASCII data ends after " + std::to_string(i / width) + " of " +
             std::to_string(vertices) + " vertices");
      const PlyProperty& p = table.properties[i % width];
      const std::optional<double> fitted = fitType(p.type, v);
      if (!fitted)
        fail("vertex " + std::to_string(i / width) + ": " + p.name + " = " + std::to_string(v) +
             " is not a " + p.type);
      table.values.push_back(*fitted);
    }
  } else if (format == "binary_little_endian") {
    size_t row_bytes = 0;
    for (const PlyProperty& p : table.properties) row_bytes += types().at(p.type).second;
    std::vector<char> row(row_bytes);
    for (size_t r = 0; r < vertices; ++r) {
      if (!in.read(row.data(), static_cast<std::streamsize>(row_bytes)))
        fail("binary data ends after " + std::to_string(r) + " of " + std::to_string(vertices) +
             " vertices");
      const char* p = row.data();
      for (const PlyProperty& property : table.properties) {
        table.values.push_back(decode(property.type, p));
        p += types().at(property.type).second;
      }
    }
  } else {
    fail("unsupported format '" + format + "' (ascii or binary_little_endian)");
  }
  return table;
}

std::string encodePly(const PlyTable& table) {
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  for (const std::string& c : table.comments) {
    // readPly() ends a line at '\n' and drops the '\r's before it; a '\r' elsewhere is text.
    if (c.find('\n') != std::string::npos || c.ends_with('\r'))
      throw std::invalid_argument("ply: a comment with a line break");
    out += "comment " + c + "\n";
  }
  out += "element vertex " + std::to_string(table.rows()) + "\n";
  for (const PlyProperty& p : table.properties) out += "property " + p.type + " " + p.name + "\n";
  out += "end_header\n";
  for (size_t i = 0; i < table.values.size(); ++i) {
    const PlyProperty& p = table.properties[i % table.properties.size()];
    if (!fitType(p.type, table.values[i]))
      throw std::invalid_argument("ply: " + p.name + " = " + std::to_string(table.values[i]) +
                                  " is not a " + p.type);
    encode(out, p.type, table.values[i]);
  }
  return out;
}

void writePly(const std::filesystem::path& file, const PlyTable& table) {
  writeFileAtomically(file, encodePly(table));
}

}  // namespace semap::map

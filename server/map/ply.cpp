#include "map/ply.h"

#include <bit>
#include <cstring>
#include <fstream>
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
  auto fail = [&](const std::string& what) {
    throw std::runtime_error(file.string() + ": " + what);
  };
  std::string line;
  std::getline(in, line);
  if (line != "ply" && line != "ply\r") fail("not a PLY file");
  PlyTable table;
  std::string format;
  size_t vertices = 0;
  bool in_vertex = false, seen_vertex = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "end_header") break;
    if (word == "format") {
      words >> format;
    } else if (word == "comment" || word == "obj_info") {
      table.comments.push_back(line.size() > 8 ? line.substr(8) : "");
    } else if (word == "element") {
      std::string name;
      size_t count = 0;
      words >> name >> count;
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
      if (type == "list") fail("list properties are not supported (point clouds only)");
      if (!in_vertex) continue;
      const auto t = types().find(type);
      if (t == types().end()) fail("unknown property type '" + type + "'");
      table.properties.push_back({name, t->second.first});
    } else if (!word.empty()) {
      fail("unexpected header line '" + line + "'");
    }
  }
  if (!in) fail("header has no end_header");
  if (!seen_vertex || table.properties.empty()) fail("no vertex element with properties");
  const size_t width = table.properties.size();
  if (vertices > (size_t{1} << 31) / width) fail("implausibly many vertices");
  table.values.resize(vertices * width);
  if (format == "ascii") {
    for (size_t i = 0; i < table.values.size(); ++i)
      if (!(in >> table.values[i]))
        fail("ASCII data ends after " + std::to_string(i / width) + " of " +
             std::to_string(vertices) + " vertices");
  } else if (format == "binary_little_endian") {
    size_t row_bytes = 0;
    for (const PlyProperty& p : table.properties) row_bytes += types().at(p.type).second;
    std::vector<char> row(row_bytes);
    for (size_t r = 0; r < vertices; ++r) {
      if (!in.read(row.data(), static_cast<std::streamsize>(row_bytes)))
        fail("binary data ends after " + std::to_string(r) + " of " + std::to_string(vertices) +
             " vertices");
      const char* p = row.data();
      for (size_t c = 0; c < width; ++c) {
        table.values[r * width + c] = decode(table.properties[c].type, p);
        p += types().at(table.properties[c].type).second;
      }
    }
  } else {
    fail("unsupported format '" + format + "' (ascii or binary_little_endian)");
  }
  return table;
}

void writePly(const std::filesystem::path& file, const PlyTable& table) {
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  for (const std::string& c : table.comments) out += "comment " + c + "\n";
  out += "element vertex " + std::to_string(table.rows()) + "\n";
  for (const PlyProperty& p : table.properties) out += "property " + p.type + " " + p.name + "\n";
  out += "end_header\n";
  for (size_t i = 0; i < table.values.size(); ++i)
    encode(out, table.properties[i % table.properties.size()].type, table.values[i]);
  writeFileAtomically(file, out);
}

}  // namespace semap::map

#include "map/ply.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/atomic_file.h"
#include "core/parallel.h"

namespace semap::map {
namespace {

static_assert(std::endian::native == std::endian::little,
              "binary PLY I/O assumes a little-endian host");

// Canonical type name of every spelling a header may use.
const std::map<std::string, std::string>& types() {
  static const std::map<std::string, std::string> t = {
      {"char", "char"},   {"int8", "char"},     {"uchar", "uchar"},   {"uint8", "uchar"},
      {"short", "short"}, {"int16", "short"},   {"ushort", "ushort"}, {"uint16", "ushort"},
      {"int", "int"},     {"int32", "int"},     {"uint", "uint"},     {"uint32", "uint"},
      {"float", "float"}, {"float32", "float"}, {"double", "double"}, {"float64", "double"}};
  return t;
}

enum class Scalar { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

Scalar scalarOf(const std::string& type) {
  static const std::map<std::string, Scalar> kinds = {
      {"char", Scalar::Int8},     {"uchar", Scalar::UInt8},   {"short", Scalar::Int16},
      {"ushort", Scalar::UInt16}, {"int", Scalar::Int32},     {"uint", Scalar::UInt32},
      {"float", Scalar::Float32}, {"double", Scalar::Float64}};
  const auto it = kinds.find(type);
  if (it == kinds.end()) throw std::invalid_argument("ply: unknown property type '" + type + "'");
  return it->second;
}

int sizeOf(Scalar s) {
  switch (s) {
    case Scalar::Int8:
    case Scalar::UInt8:
      return 1;
    case Scalar::Int16:
    case Scalar::UInt16:
      return 2;
    case Scalar::Int32:
    case Scalar::UInt32:
    case Scalar::Float32:
      return 4;
    case Scalar::Float64:
      return 8;
  }
  return 8;
}

// Each property's scalar kind and byte offset in a binary row; the row's size.
struct RowLayout {
  std::vector<Scalar> kinds;
  std::vector<size_t> offsets;
  size_t bytes = 0;

  explicit RowLayout(const std::vector<PlyProperty>& properties) {
    for (const PlyProperty& p : properties) {
      kinds.push_back(scalarOf(p.type));
      offsets.push_back(bytes);
      bytes += static_cast<size_t>(sizeOf(kinds.back()));
    }
  }
};

template <typename T>
T readScalar(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

double decode(Scalar s, const char* p) {
  switch (s) {
    case Scalar::Int8:
      return readScalar<int8_t>(p);
    case Scalar::UInt8:
      return readScalar<uint8_t>(p);
    case Scalar::Int16:
      return readScalar<int16_t>(p);
    case Scalar::UInt16:
      return readScalar<uint16_t>(p);
    case Scalar::Int32:
      return readScalar<int32_t>(p);
    case Scalar::UInt32:
      return readScalar<uint32_t>(p);
    case Scalar::Float32:
      return readScalar<float>(p);
    case Scalar::Float64:
      return readScalar<double>(p);
  }
  return 0;
}

template <typename T>
bool fitsInteger(double v) {
  return v >= std::numeric_limits<T>::min() && v <= std::numeric_limits<T>::max() &&
         v == std::floor(v);
}

// Whether `v` as a value of kind `s` holds it: exactly for the integer types (NaN, fractions
// and values out of range do not fit); a float holds any value within its range (rounded to
// the nearest float), a double any value. Keeps what is read equal to what is written back.
bool fits(Scalar s, double v) {
  switch (s) {
    case Scalar::Int8:
      return fitsInteger<int8_t>(v);
    case Scalar::UInt8:
      return fitsInteger<uint8_t>(v);
    case Scalar::Int16:
      return fitsInteger<int16_t>(v);
    case Scalar::UInt16:
      return fitsInteger<uint16_t>(v);
    case Scalar::Int32:
      return fitsInteger<int32_t>(v);
    case Scalar::UInt32:
      return fitsInteger<uint32_t>(v);
    case Scalar::Float32:
      return !(std::isfinite(v) && std::abs(v) > std::numeric_limits<float>::max());
    case Scalar::Float64:
      return true;
  }
  return false;
}

// `v` of kind `s` as read back: a float rounds, the integers are exact (see fits).
double asStored(Scalar s, double v) {
  return s == Scalar::Float32 ? static_cast<double>(static_cast<float>(v)) : v;
}

template <typename T>
void store(char* out, double v) {
  const T t = static_cast<T>(v);
  std::memcpy(out, &t, sizeof(T));
}

// Writes `v` as kind `s` at `out`; `v` must fit.
void encode(Scalar s, double v, char* out) {
  switch (s) {
    case Scalar::Int8:
      return store<int8_t>(out, v);
    case Scalar::UInt8:
      return store<uint8_t>(out, v);
    case Scalar::Int16:
      return store<int16_t>(out, v);
    case Scalar::UInt16:
      return store<uint16_t>(out, v);
    case Scalar::Int32:
      return store<int32_t>(out, v);
    case Scalar::UInt32:
      return store<uint32_t>(out, v);
    case Scalar::Float32:
      return store<float>(out, v);
    case Scalar::Float64:
      return store<double>(out, v);
  }
}

// Vertices are read into a table grown as they arrive, so a header that claims billions of
// vertices in a short file fails on the missing data instead of allocating for them first;
// where the stream's length shows the data is all there, the table is allocated once.
constexpr size_t kMaxReservedValues = size_t{1} << 20;
// Binary rows are read and written this many bytes at a time.
constexpr size_t kSlabBytes = size_t{4} << 20;

// Bytes left in `in` from its position, or 0 when it cannot tell.
size_t bytesLeft(std::istream& in) {
  const std::streampos here = in.tellg();
  if (here < 0) return 0;
  in.seekg(0, std::ios::end);
  const std::streampos end = in.tellg();
  in.seekg(here);
  return end > here ? static_cast<size_t>(end - here) : 0;
}

}  // namespace

std::optional<size_t> PlyTable::column(const std::string& name) const {
  for (size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == name) return i;
  return std::nullopt;
}

void PlyTable::addColumn(PlyProperty property, const std::vector<double>& column_values) {
  addColumns({std::move(property)}, {column_values});
}

void PlyTable::addColumns(std::vector<PlyProperty> added,
                          const std::vector<std::vector<double>>& columns) {
  if (added.size() != columns.size())
    throw std::invalid_argument("ply: a column for every added property");
  if (added.empty()) return;
  const size_t width = properties.size(), extra = added.size();
  const size_t n = width > 0 ? rows() : columns[0].size();
  for (const std::vector<double>& c : columns)
    if (c.size() != n) throw std::invalid_argument("ply: column length differs from rows");
  std::vector<double> widened(n * (width + extra));
  for (size_t r = 0; r < n; ++r) {
    double* row = &widened[r * (width + extra)];
    std::copy_n(values.begin() + static_cast<std::ptrdiff_t>(r * width), width, row);
    for (size_t c = 0; c < extra; ++c) row[width + c] = columns[c][r];
  }
  for (PlyProperty& p : added) properties.push_back(std::move(p));
  values = std::move(widened);
}

PlyTable readPly(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  return readPly(in, file.string());
}

PlyHeader readPlyHeader(std::istream& in, const std::string& source) {
  auto fail = [&](const std::string& what) { throw std::runtime_error(source + ": " + what); };
  std::string line;
  std::getline(in, line);
  if (line != "ply" && line != "ply\r") fail("not a PLY file");
  PlyHeader header;
  bool in_vertex = false, seen_vertex = false;
  while (std::getline(in, line)) {
    while (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "end_header") break;
    if (word == "format") {
      words >> header.format;
    } else if (word == "comment" || word == "obj_info") {
      const size_t text = line.find_first_not_of(' ', line.find(word) + word.size());
      header.comments.push_back(text == std::string::npos ? "" : line.substr(text));
    } else if (word == "element") {
      std::string name;
      size_t count = 0;
      if (!(words >> name >> count)) fail("bad element line '" + line + "'");
      if (name == "vertex") {
        if (seen_vertex) fail("two vertex elements");
        seen_vertex = in_vertex = true;
        header.vertices = count;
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
      header.properties.push_back({name, t->second});
    } else if (!word.empty()) {
      fail("unexpected header line '" + line + "'");
    }
  }
  if (!in) fail("header has no end_header");
  if (!seen_vertex || header.properties.empty()) fail("no vertex element with properties");
  if (header.vertices > (size_t{1} << 31) / header.properties.size())
    fail("implausibly many vertices");
  return header;
}

PlyTable readPly(std::istream& in, const std::string& source) {
  auto fail = [&](const std::string& what) { throw std::runtime_error(source + ": " + what); };
  PlyHeader header = readPlyHeader(in, source);
  PlyTable table;
  table.properties = std::move(header.properties);
  table.comments = std::move(header.comments);
  const std::string& format = header.format;
  const size_t vertices = header.vertices;
  const size_t width = table.properties.size();
  const size_t total = vertices * width;
  table.values.reserve(std::min(total, kMaxReservedValues));
  const RowLayout layout(table.properties);
  if (format == "ascii") {
    for (size_t i = 0; i < total; ++i) {
      double v;
      if (!(in >> v))
        fail("ASCII data ends after " + std::to_string(i / width) + " of " +
             std::to_string(vertices) + " vertices");
      const PlyProperty& p = table.properties[i % width];
      const Scalar kind = layout.kinds[i % width];
      if (!fits(kind, v))
        fail("vertex " + std::to_string(i / width) + ": " + p.name + " = " + std::to_string(v) +
             " is not a " + p.type);
      table.values.push_back(asStored(kind, v));
    }
  } else if (format == "binary_little_endian") {
    // In slabs of rows: one read per slab, values appended as they are decoded.
    if (bytesLeft(in) >= vertices * layout.bytes) table.values.reserve(total);
    const size_t slab_rows = std::max<size_t>(1, kSlabBytes / layout.bytes);
    std::vector<char> slab;
    for (size_t first = 0; first < vertices; first += slab_rows) {
      const size_t count = std::min(slab_rows, vertices - first);
      slab.resize(count * layout.bytes);
      in.read(slab.data(), static_cast<std::streamsize>(slab.size()));
      const size_t complete = static_cast<size_t>(in.gcount()) / layout.bytes;
      for (size_t r = 0; r < complete; ++r) {
        const char* row = slab.data() + r * layout.bytes;
        for (size_t c = 0; c < width; ++c)
          table.values.push_back(decode(layout.kinds[c], row + layout.offsets[c]));
      }
      if (complete < count)
        fail("binary data ends after " + std::to_string(first + complete) + " of " +
             std::to_string(vertices) + " vertices");
    }
  } else {
    fail("unsupported format '" + format + "' (ascii or binary_little_endian)");
  }
  return table;
}

namespace {

// Columns [first, last) of one row from `value` (advanced past them); throws for a value its
// type cannot hold.
void encodeColumns(const double*& value, char* row, const RowLayout& layout,
                   const std::vector<PlyProperty>& properties, size_t first, size_t last) {
  for (size_t c = first; c < last; ++c) {
    const double v = *value++;
    if (!fits(layout.kinds[c], v))
      throw std::invalid_argument("ply: " + properties[c].name + " = " + std::to_string(v) +
                                  " is not a " + properties[c].type);
    encode(layout.kinds[c], v, row + layout.offsets[c]);
  }
}

// The binary writer behind both sources: `own(first, count, slab, layout)` writes the own
// columns of rows [first, first + count) at the start of the slab's rows.
using OwnRows =
    std::function<void(size_t first, size_t count, char* slab, const RowLayout& layout)>;

// A binary file's header and its rows encoded a slab at a time, from any thread.
class BinaryRows {
 public:
  BinaryRows(const std::vector<PlyProperty>& own_properties,
             const std::vector<std::string>& comments, size_t rows, OwnRows own,
             const PlyAppendedColumns& appended)
      : properties_(withAppended(own_properties, appended)),
        rows_(rows),
        own_count_(own_properties.size()),
        own_(std::move(own)),
        appended_(appended),
        layout_(properties_) {
    header_ = "ply\nformat binary_little_endian 1.0\n";
    for (const std::string& c : comments) {
      // readPly() ends a line at '\n' and drops the '\r's before it; a '\r' elsewhere is text.
      if (c.find('\n') != std::string::npos || c.ends_with('\r'))
        throw std::invalid_argument("ply: a comment with a line break");
      header_ += "comment " + c + "\n";
    }
    if (!appended.properties.empty() && (!appended.fill || own_properties.empty()))
      throw std::invalid_argument("ply: appended columns need a fill and a table with rows");
    header_ += "element vertex " + std::to_string(rows) + "\n";
    for (const PlyProperty& p : properties_) header_ += "property " + p.type + " " + p.name + "\n";
    header_ += "end_header\n";
  }

  const std::string& header() const { return header_; }
  size_t slabRows() const {
    return std::max<size_t>(1, kSlabBytes / std::max<size_t>(1, layout_.bytes));
  }
  size_t slabs() const { return (rows_ + slabRows() - 1) / slabRows(); }
  // Where slab k starts in the file.
  uint64_t slabOffset(size_t k) const {
    return header_.size() + uint64_t{k} * slabRows() * layout_.bytes;
  }

  // Slab k's bytes into `slab`; `added` is the caller's scratch for the appended values.
  void encode(size_t k, std::vector<char>& slab, std::vector<double>& added) const {
    const size_t first = k * slabRows(), count = std::min(slabRows(), rows_ - first);
    const size_t extra = appended_.properties.size();
    slab.resize(count * layout_.bytes);
    own_(first, count, slab.data(), layout_);
    added.resize(count * extra);
    if (extra > 0) appended_.fill(first, count, added.data());
    const double* value = added.data();
    char* row = slab.data();
    for (size_t r = 0; r < count; ++r, row += layout_.bytes)
      encodeColumns(value, row, layout_, properties_, own_count_, own_count_ + extra);
  }

 private:
  static std::vector<PlyProperty> withAppended(std::vector<PlyProperty> properties,
                                               const PlyAppendedColumns& appended) {
    properties.insert(properties.end(), appended.properties.begin(), appended.properties.end());
    return properties;
  }

  std::vector<PlyProperty> properties_;
  size_t rows_, own_count_;
  OwnRows own_;
  const PlyAppendedColumns& appended_;
  RowLayout layout_;
  std::string header_;
};

void writeBinary(std::ostream& out, const BinaryRows& rows) {
  out.write(rows.header().data(), static_cast<std::streamsize>(rows.header().size()));
  std::vector<char> slab;
  std::vector<double> added;
  for (size_t k = 0; k < rows.slabs(); ++k) {
    rows.encode(k, slab, added);
    out.write(slab.data(), static_cast<std::streamsize>(slab.size()));
  }
}

// The slabs encoded and written on all cores, each at its place in the file.
void writeBinary(const std::filesystem::path& file, const BinaryRows& rows) {
  writeFileAtomicallyAtOffsets(file, [&](const OffsetWriter& out) {
    out.write(0, rows.header());
    parallelFor(rows.slabs(), [&](size_t first, size_t last) {
      std::vector<char> slab;
      std::vector<double> added;
      for (size_t k = first; k < last; ++k) {
        rows.encode(k, slab, added);
        out.write(rows.slabOffset(k), {slab.data(), slab.size()});
      }
    });
  });
}

}  // namespace

namespace {

OwnRows ownRowsOf(const PlyTable& table) {
  return [&table](size_t first, size_t count, char* slab, const RowLayout& layout) {
    const size_t width = table.properties.size();
    const double* value = table.values.data() + first * width;
    char* row = slab;
    for (size_t r = 0; r < count; ++r, row += layout.bytes)
      encodeColumns(value, row, layout, table.properties, 0, width);
  };
}

}  // namespace

void writePly(std::ostream& out, const PlyTable& table, const PlyAppendedColumns& appended) {
  writeBinary(
      out, BinaryRows(table.properties, table.comments, table.rows(), ownRowsOf(table), appended));
}

std::string encodePly(const PlyTable& table) {
  std::ostringstream out;
  writePly(out, table);
  return std::move(out).str();
}

void writePly(const std::filesystem::path& file, const PlyTable& table,
              const PlyAppendedColumns& appended) {
  writeBinary(
      file, BinaryRows(table.properties, table.comments, table.rows(), ownRowsOf(table), appended));
}

void writePly(const std::filesystem::path& file, size_t rows, const PlyAppendedColumns& columns,
              const std::vector<std::string>& comments) {
  if (!columns.fill) throw std::invalid_argument("ply: generated rows need a fill");
  const OwnRows own = [&](size_t first, size_t count, char* slab, const RowLayout& layout) {
    std::vector<double> values(count * columns.properties.size());
    columns.fill(first, count, values.data());
    const double* value = values.data();
    char* row = slab;
    for (size_t r = 0; r < count; ++r, row += layout.bytes)
      encodeColumns(value, row, layout, columns.properties, 0, columns.properties.size());
  };
  const PlyAppendedColumns none;
  writeBinary(file, BinaryRows(columns.properties, comments, rows, own, none));
}

std::optional<MappedPly> MappedPly::open(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  PlyHeader header = readPlyHeader(in, file.string());
  if (header.format != "binary_little_endian") return std::nullopt;
  const std::streampos data = in.tellg();
  in.close();
  MappedPly ply;
  const RowLayout layout(header.properties);
  for (Scalar kind : layout.kinds) {
    ply.kinds_.push_back(static_cast<int>(kind));
    ply.is_float_.push_back(kind == Scalar::Float32);
  }
  ply.offsets_ = layout.offsets;
  ply.row_bytes_ = layout.bytes;
  ply.header_ = std::move(header);
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot read " + file.string());
  struct stat status {};
  const bool sized = ::fstat(fd, &status) == 0;
  const auto bytes = sized ? static_cast<size_t>(status.st_size) : 0;
  const auto begin = static_cast<size_t>(data);
  const size_t needed = ply.rows() * ply.row_bytes_;
  if (!sized || bytes < begin || bytes - begin < needed) {
    ::close(fd);
    const size_t complete =
        bytes > begin ? (bytes - begin) / std::max<size_t>(1, ply.row_bytes_) : 0;
    throw std::runtime_error(file.string() + ": binary data ends after " +
                             std::to_string(complete) + " of " + std::to_string(ply.rows()) +
                             " vertices");
  }
  if (bytes > 0) {
    // Populated at once: every row is read, and one call maps the cached file faster than a
    // page fault per 4 KiB would (8 000 of them for a 400 k-point cloud).
    void* map = ::mmap(nullptr, bytes, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (map == MAP_FAILED) {
      ::close(fd);
      throw std::runtime_error("cannot map " + file.string());
    }
    ply.map_ = std::unique_ptr<void, Unmap>(map, Unmap{bytes});
    ply.rows_ = static_cast<const char*>(map) + begin;
  }
  ::close(fd);
  return ply;
}

void MappedPly::Unmap::operator()(void* map) const { ::munmap(map, bytes); }

std::optional<size_t> MappedPly::column(const std::string& name) const {
  for (size_t i = 0; i < header_.properties.size(); ++i)
    if (header_.properties[i].name == name) return i;
  return std::nullopt;
}

double MappedPly::decodeOther(const char* value, size_t c) const {
  return decode(static_cast<Scalar>(kinds_[c]), value);
}

void writePly(const std::filesystem::path& file, const MappedPly& source,
              const PlyAppendedColumns& appended) {
  OwnRows own = [&](size_t first, size_t count, char* slab, const RowLayout& layout) {
    for (size_t r = 0; r < count; ++r)
      std::memcpy(slab + r * layout.bytes, source.row(first + r), source.rowBytes());
  };
  writeBinary(file, BinaryRows(source.properties(), source.comments(), source.rows(),
                               std::move(own), appended));
}

}  // namespace semap::map

// PLY point tables: read ASCII or binary little-endian PLY with one `vertex` element and
// any scalar properties; write binary little-endian PLY that CloudCompare, MeshLab, Open3D
// and plyfile read. Values are held as doubles with their declared types, so what is read
// is written back unchanged.
#pragma once

#include <cstring>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace semap::map {

struct PlyProperty {
  std::string name;
  std::string type;  // char uchar short ushort int uint float double (int8 ... float64 accepted)
};

struct PlyTable {
  std::vector<PlyProperty> properties;
  std::vector<double> values;  // row-major, properties.size() per vertex
  std::vector<std::string> comments;

  size_t rows() const { return properties.empty() ? 0 : values.size() / properties.size(); }
  std::optional<size_t> column(const std::string& name) const;
  double at(size_t row, size_t column) const { return values[row * properties.size() + column]; }
  // Appends a column (filled with `values`, one per row).
  void addColumn(PlyProperty property, const std::vector<double>& column_values);
  // Appends several columns at once (one copy of the table instead of one per column).
  void addColumns(std::vector<PlyProperty> properties,
                  const std::vector<std::vector<double>>& columns);
};

// A PLY header: the vertex element's properties and count, the comments, the format.
struct PlyHeader {
  std::vector<PlyProperty> properties;
  std::vector<std::string> comments;
  std::string format;  // "ascii", "binary_little_endian", ...
  size_t vertices = 0;
};
// Reads up to and including end_header; throws std::runtime_error as readPly does.
PlyHeader readPlyHeader(std::istream& in, const std::string& source);

// Throws std::runtime_error naming the file and what is wrong (not PLY, unsupported format
// or type, list properties, a second element with rows, truncated data, an ASCII value that
// its type cannot hold).
PlyTable readPly(const std::filesystem::path& file);
// The same from a stream; `source` names it in errors.
PlyTable readPly(std::istream& in, const std::string& source);
// Columns written after a table's own in every row, made as the rows are written (a slab at a
// time), so that a table and its new columns are never held side by side in memory.
struct PlyAppendedColumns {
  std::vector<PlyProperty> properties;
  // Writes properties.size() values for each of the `count` rows from `first`, row-major.
  // Writing to a file calls it from several threads at once, for rows of their own.
  std::function<void(size_t first, size_t count, double* out)> fill;
};

// Binary little endian. Throws std::invalid_argument for a value that its property's type
// cannot hold or a comment with a line break ('\n', or '\r' at its end).
std::string encodePly(const PlyTable& table);
// The same bytes onto a stream, in slabs of rows (no copy of the whole file in memory), with
// `appended` columns after the table's own.
void writePly(std::ostream& out, const PlyTable& table, const PlyAppendedColumns& appended = {});
// writePly() to a temporary name, renamed once complete; the slabs are encoded and written on
// all cores.
void writePly(const std::filesystem::path& file, const PlyTable& table,
              const PlyAppendedColumns& appended = {});

// A cloud that is never held as a table: `rows` rows of `columns` (properties and fill), made
// as they are written, a slab at a time on all cores, to a temporary name renamed once
// complete.
void writePly(const std::filesystem::path& file, size_t rows, const PlyAppendedColumns& columns,
              const std::vector<std::string>& comments = {});

// A binary little-endian PLY file's vertex rows as they lie in the file, mapped into memory:
// read without decoding them into a table, written back by copying their bytes. For `semap
// crf`, which reads a cloud and writes it back with columns added: at 400 k points and 20
// properties it spares a 64 MB table of doubles and its decoding and encoding.
class MappedPly {
 public:
  // The file mapped, or nothing when it is not binary little endian (read it with readPly).
  // Throws std::runtime_error as readPly does for a bad header or truncated rows.
  static std::optional<MappedPly> open(const std::filesystem::path& file);

  const std::vector<PlyProperty>& properties() const { return header_.properties; }
  const std::vector<std::string>& comments() const { return header_.comments; }
  // A comment for the file written from it.
  void addComment(std::string comment) { header_.comments.push_back(std::move(comment)); }
  size_t rows() const { return header_.vertices; }
  size_t rowBytes() const { return row_bytes_; }
  const char* row(size_t r) const { return rows_ + r * row_bytes_; }
  std::optional<size_t> column(const std::string& name) const;
  // Row r's value of column c, as readPly would hold it. Float columns, the usual case, are
  // read here inline: a CRF input reads 20 values per row.
  double at(size_t r, size_t c) const {
    const char* value = row(r) + offsets_[c];
    if (!is_float_[c]) return decodeOther(value, c);
    float f;
    std::memcpy(&f, value, sizeof f);
    return f;
  }

 private:
  MappedPly() = default;
  // Unmaps the file's `bytes` when the last owner goes (moves carry it along).
  struct Unmap {
    size_t bytes;  // value-initialised by an empty unique_ptr
    void operator()(void* map) const;
  };
  PlyHeader header_;
  double decodeOther(const char* value, size_t c) const;
  std::vector<int> kinds_;      // per column: its scalar kind (ply.cpp)
  std::vector<char> is_float_;  // per column: a 32-bit float
  std::vector<size_t> offsets_;
  size_t row_bytes_ = 0;
  std::unique_ptr<void, Unmap> map_;
  const char* rows_ = nullptr;  // within map_
};

// `source`'s rows and `appended` columns after them, as writePly(file, table, appended) would
// write the same cloud read into a table.
void writePly(const std::filesystem::path& file, const MappedPly& source,
              const PlyAppendedColumns& appended = {});

}  // namespace semap::map

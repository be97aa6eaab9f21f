// PLY point tables: read ASCII or binary little-endian PLY with one `vertex` element and
// any scalar properties; write binary little-endian PLY that CloudCompare, MeshLab, Open3D
// and plyfile read. Values are held as doubles with their declared types, so what is read
// is written back unchanged.
#pragma once

#include <filesystem>
#include <functional>
#include <iosfwd>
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
  std::function<void(size_t first, size_t count, double* out)> fill;
};

// Binary little endian. Throws std::invalid_argument for a value that its property's type
// cannot hold or a comment with a line break ('\n', or '\r' at its end).
std::string encodePly(const PlyTable& table);
// The same bytes onto a stream, in slabs of rows (no copy of the whole file in memory), with
// `appended` columns after the table's own.
void writePly(std::ostream& out, const PlyTable& table, const PlyAppendedColumns& appended = {});
// writePly() to a temporary name, renamed once complete.
void writePly(const std::filesystem::path& file, const PlyTable& table,
              const PlyAppendedColumns& appended = {});

}  // namespace semap::map

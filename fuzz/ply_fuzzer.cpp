// PLY files (`semap crf IN.ply`, and any PLY semap reads back): what is read is written back
// unchanged; a table that is a CRF cloud gives the CRF finite marginals that sum to 1.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "crf_check.h"
#include "fuzz_check.h"
#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"
#include "map/crf_cloud.h"
#include "map/ply.h"

using namespace semap;

namespace {

// Running the C++ reference CRF on larger clouds only costs time per input.
constexpr size_t kMaxCrfPoints = 256;

bool sameValue(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0 || a == b; }

void checkRoundTrip(const map::PlyTable& table) {
  std::istringstream encoded(map::encodePly(table));  // every value read fits its type
  const map::PlyTable back = map::readPly(encoded, "re-encoded");
  fuzz::check(back.properties.size() == table.properties.size() && back.rows() == table.rows() &&
                  back.comments == table.comments,
              "PLY round trip changed the header");
  for (size_t i = 0; i < table.properties.size(); ++i)
    fuzz::check(back.properties[i].name == table.properties[i].name &&
                    back.properties[i].type == table.properties[i].type,
                "PLY round trip changed a property");
  for (size_t i = 0; i < table.values.size(); ++i)
    fuzz::check(sameValue(back.values[i], table.values[i]), "PLY round trip changed a value");
}

void checkCrf(const map::PlyTable& table) {
  gpu::crf::CrfInput input;
  try {
    input = map::crfInputFromPly(table, "input");
  } catch (const std::runtime_error&) {
    return;
  }
  if (input.size() > kMaxCrfPoints) return;
  gpu::crf::CrfOptions options;
  options.validate(input.classes);
  options = options.resolved(map::referenceScale(input));
  fuzz::checkReferenceCrf(input, options);
}

// The same bytes as a file, mapped (what `semap crf` reads binary files with): it fails where
// the table failed and holds the table's values where it did not.
void checkMapped(const uint8_t* data, size_t size, const map::PlyTable* table) {
  static const std::string file = (std::filesystem::temp_directory_path() /
                                   ("ply_fuzzer_" + std::to_string(::getpid()) + ".ply"))
                                      .string();
  std::ofstream(file, std::ios::binary)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  std::optional<map::MappedPly> mapped;
  try {
    mapped = map::MappedPly::open(file);
  } catch (const std::runtime_error&) {
    fuzz::check(table == nullptr, "a file readPly reads was not mapped");
    return;
  }
  if (!mapped) return;  // not binary: read as a table only
  fuzz::check(table != nullptr, "a file readPly refuses was mapped");
  fuzz::check(
      mapped->rows() == table->rows() && mapped->properties().size() == table->properties.size(),
      "the mapped file's shape differs from the table's");
  for (size_t r = 0; r < table->rows(); ++r)
    for (size_t c = 0; c < table->properties.size(); ++c)
      fuzz::check(sameValue(mapped->at(r, c), table->at(r, c)), "a mapped value differs");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in{std::string(fuzz::text(data, size))};
  map::PlyTable table;
  try {
    table = map::readPly(in, "input");
  } catch (const std::runtime_error&) {
    checkMapped(data, size, nullptr);
    return 0;
  }
  checkMapped(data, size, &table);
  fuzz::check(table.values.size() == table.rows() * table.properties.size(),
              "values are not whole rows");
  checkRoundTrip(table);
  checkCrf(table);
  return 0;
}

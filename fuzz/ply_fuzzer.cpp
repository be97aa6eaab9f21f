// PLY files (`semap crf IN.ply`, and any PLY semap reads back): what is read is written back
// unchanged; a table that is a CRF cloud gives the CRF finite marginals that sum to 1.
#include <cstring>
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

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in{std::string(fuzz::text(data, size))};
  map::PlyTable table;
  try {
    table = map::readPly(in, "input");
  } catch (const std::runtime_error&) {
    return 0;
  }
  fuzz::check(table.values.size() == table.rows() * table.properties.size(),
              "values are not whole rows");
  checkRoundTrip(table);
  checkCrf(table);
  return 0;
}

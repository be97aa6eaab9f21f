// PLY files (`semap crf IN.ply`, and any PLY semap reads back): what is read is written back
// unchanged; a table that is a CRF cloud gives the CRF finite marginals that sum to 1.
#include <cmath>
#include <cstring>
#include <sstream>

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
  std::vector<float> q;
  try {
    q = gpu::crf::meanField(input, options);
  } catch (const std::invalid_argument&) {  // the cell grid cannot span the cloud: said so
    return;
  }
  const size_t m = static_cast<size_t>(input.classes);
  fuzz::check(q.size() == input.size() * m, "CRF output has the wrong size");
  for (size_t i = 0; i < input.size(); ++i) {
    double sum = 0;
    for (size_t l = 0; l < m; ++l) {
      fuzz::check(std::isfinite(q[i * m + l]) && q[i * m + l] >= 0, "CRF marginal not finite");
      sum += q[i * m + l];
    }
    fuzz::check(std::abs(sum - 1) < 1e-3, "CRF marginals do not sum to 1");
  }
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

// The CRF run by the harnesses whose input reaches it (PLY clouds, options): the C++ reference
// and the C++ path that `semap crf` takes on a CPU-only machine (gpu/crf/crf_cpu.h). Each may
// refuse a cloud its cell grid cannot span (std::invalid_argument, said so), and otherwise
// gives finite marginals that sum to 1 for every point.
#pragma once

#include <cmath>

#include "fuzz_check.h"
#include "gpu/crf/crf_reference.h"
#include "gpu/crf/dense_crf.h"

namespace semap::fuzz {

inline void checkMarginals(const std::vector<float>& q, const gpu::crf::CrfInput& input) {
  const size_t m = static_cast<size_t>(input.classes);
  check(q.size() == input.size() * m, "CRF output has the wrong size");
  for (size_t i = 0; i < input.size(); ++i) {
    double sum = 0;
    for (size_t l = 0; l < m; ++l) {
      check(std::isfinite(q[i * m + l]) && q[i * m + l] >= 0, "CRF marginal not finite");
      sum += q[i * m + l];
    }
    check(std::abs(sum - 1) < 1e-3, "CRF marginals do not sum to 1");
  }
}

inline void checkReferenceCrf(const gpu::crf::CrfInput& input,
                              const gpu::crf::CrfOptions& options) {
  for (const bool reference : {true, false}) {
    std::vector<float> q;
    try {
      q = reference ? gpu::crf::meanField(input, options) : gpu::crf::DenseCrf(options).run(input);
    } catch (const std::invalid_argument&) {
      continue;
    }
    checkMarginals(q, input);
  }
}

}  // namespace semap::fuzz

// The dense CRF's input read from a PLY table (`semap crf`): x y z, optional nx ny nz and
// prob_0 .. prob_{M-1}, rows summing to 1.
#pragma once

#include <string>

#include "gpu/crf/crf_reference.h"
#include "map/ply.h"

namespace semap::map {

// Throws std::runtime_error naming `file` and the problem: a missing or partial property
// set, M outside 2..64, no points, a coordinate that is not finite or out of float range, a
// NaN normal, a probability outside [0, 1], a row whose sum is off by more than 0.05.
// Positions are relative to the cloud's centroid (the CRF depends only on differences).
gpu::crf::CrfInput crfInputFromPly(const PlyTable& table, const std::string& file);
// The same from a mapped binary PLY.
gpu::crf::CrfInput crfInputFromPly(const MappedPly& ply, const std::string& file);

// A PLY has no camera: its reference scale (CrfOptions::resolved) is the median distance
// of the points from their centroid.
double referenceScale(const gpu::crf::CrfInput& input);

}  // namespace semap::map

// A labelled point cloud as a Draco file (.drc): POSITION (float x 3, quantised), COLOR
// (uint8 x 3) and five GENERIC attributes named by attribute metadata ("name": label,
// confidence, crf_label, crf_confidence, dynamic: 1 for a point seen moving), with the class set in
// the cloud's metadata
// ("class_set": its name, "classes": the names joined by commas). Debian's draco_decoder and
// three's DRACOLoader (with explicit attribute ids) read it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/class_set.h"

namespace semap::map {

struct LabelledCloud {
  std::vector<Eigen::Vector3f> position;
  std::vector<std::array<uint8_t, 3>> rgb;
  std::vector<uint8_t> label, crf_label;
  std::vector<float> confidence, crf_confidence;
  std::vector<uint8_t> dynamic;  // 1 = seen moving
  size_t size() const { return position.size(); }
};

struct DracoOptions {  // not JSON: the export format, fixed
  // 14 bits keep a position within 1/16384 of the cloud's extent (0.3 mm over 5 m).
  int position_bits = 14;
  // Draco's speed 0-10: 5 halves the encode time of 0-3 for ~1.6x the size
  // (docs/notes/dependencies.md); 10 encodes sequentially and keeps the point order (about 2x
  // larger again).
  int speed = 5;
};

std::vector<char> encodeDraco(const LabelledCloud& cloud, const ClassSet& classes,
                              const DracoOptions& options = {});
// Written atomically; throws std::runtime_error naming the file.
void writeDraco(const std::filesystem::path& file, const LabelledCloud& cloud,
                const ClassSet& classes, const DracoOptions& options = {});

}  // namespace semap::map

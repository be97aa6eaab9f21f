// Per-pixel class probabilities of one image, quantised to 8 bits per class (docs/architecture.md
// §5): what a segmenter produces for a keyframe and what fusion consumes. Stored row-major, classes
// innermost (H x W x M). Files are NumPy .npy (uint8, shape (H, W, M)), so other tools read them
// with numpy.load.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace semap {

struct ScoreMap {
  int width = 0;
  int height = 0;
  int classes = 0;
  std::vector<uint8_t> data;  // probability * 255, rounded

  ScoreMap() = default;
  ScoreMap(int w, int h, int m) : width(w), height(h), classes(m), data(size_t(w) * h * m, 0) {}

  uint8_t* pixel(int x, int y) { return data.data() + (size_t(y) * width + x) * classes; }
  const uint8_t* pixel(int x, int y) const {
    return data.data() + (size_t(y) * width + x) * classes;
  }
  // The most probable class at (x, y); ties go to the lower index.
  int argmax(int x, int y) const;
};

void saveNpy(const ScoreMap& scores, const std::filesystem::path& file);
// Throws std::runtime_error naming the file for anything but a uint8 (H, W, M) C-order array.
ScoreMap loadNpy(const std::filesystem::path& file);

}  // namespace semap

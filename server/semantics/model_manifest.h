// A model manifest: the JSON file beside a network's weights that says how to run it.
//
// {
//   "name": "enet-cityscapes",
//   "format": "torch",                      // onnx | torch | caffe | tensorflow
//   "files": {"model": "enet-model.net"},   // caffe/tensorflow also need "config"
//   "input": {"width": 480, "height": 352,  // network input size, pixels
//             "keep_aspect": false,         // true: width fixed, height from the image
//             "size_multiple": 8,           // with keep_aspect, height rounded to this
//             "scale": 0.00392156862745098, "mean": [0, 0, 0], "std": [1, 1, 1],
//             "channel_order": "RGB"},      // what the network expects (images are BGR)
//                 // each input value is (pixel * scale - mean[c]) / std[c], c in channel_order
//   "class_set": "cityscapes19",            // the classes the output channels stand for
//   "output_channels": ["unlabeled", "road", ...],  // channel i's class; names outside the
//                                                   // set are ignored (dropped)
//   "remap": {"camvid11": {"road": "road", "sidewalk": "pavement", ...}}  // optional
// }
//
// Relative file names are looked up beside the manifest, then in <dir>/<name>/ for each
// directory of the model search path (core/paths.h), so a manifest in the repository can
// name weights that live in ../shared/models.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/class_set.h"
#include "semantics/class_remap.h"

namespace semap::semantics {

// The model for real inputs when none is named: semap's own DeepLab-style network trained on
// CamVid (models/semap-deeplab-camvid, recipe in tools/train/), 11 road-scene classes.
inline constexpr const char* kDefaultModel = "semap-deeplab-camvid";

struct ModelManifest {
  std::filesystem::path manifest_file;
  std::string name;
  std::string format;                 // onnx | torch | caffe | tensorflow
  std::filesystem::path model_file;   // resolved, exists
  std::filesystem::path config_file;  // resolved, exists; empty unless needed
  int input_width = 0;
  int input_height = 0;
  bool keep_aspect = false;
  int size_multiple = 8;
  double scale = 1.0;
  std::array<double, 3> mean{0, 0, 0};    // in the network's channel order
  std::array<double, 3> stddev{1, 1, 1};  // "std" in the JSON
  bool rgb = true;                        // the network expects RGB (swap OpenCV's BGR)
  ClassSet class_set;
  std::vector<std::string> output_channels;
  std::map<std::string, std::map<std::string, std::string>> remaps;  // target set -> table

  // The remap from the network's output channels to `target`: the manifest's table, else a
  // built-in one, else by equal names when target is the model's own set. Throws naming the
  // sets the model can produce otherwise.
  ClassRemap remapTo(const ClassSet& target) const;
  // The channel layout as a class set (one class per output channel).
  ClassSet channelSet() const;
};

// Reads and validates a manifest; throws std::runtime_error naming the file and the problem
// (unknown format, missing field, weights not found, unknown class set, bad remap).
ModelManifest loadManifest(const std::filesystem::path& file);
// The same from the manifest's text; `file` is where it lives (model files are relative to
// its folder).
ModelManifest parseManifest(std::string_view text, const std::filesystem::path& file);

// A manifest by model name (a directory <dir>/<name>/manifest.json on the search path) or a
// path to a manifest file. Throws listing the places looked in.
ModelManifest findModel(const std::string& name_or_path);

// A model found on the search path: its manifest, or why it cannot be used (a manifest whose
// weights are missing, for example).
struct ModelListing {
  std::string name;  // the directory name, which --model and the API's `model` take
  std::optional<ModelManifest> manifest;
  std::string error;  // set when manifest is empty
};

// Every <dir>/<name>/manifest.json on the model search path, by name; a name found in two
// directories is listed once, as findModel would resolve it.
std::vector<ModelListing> listModels();

}  // namespace semap::semantics

// Model manifests (`--model MANIFEST`, models/*/manifest.json): an accepted manifest has
// sizes, normalisation and channels in range, and can remap to its own class set and to
// every set it declares a remap for.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "fuzz_check.h"
#include "semantics/model_manifest.h"

using namespace semap;
namespace fs = std::filesystem;

namespace {

fs::path manifest_file;

}  // namespace

// A model folder for the manifests to name files in: model.onnx and graph.pbtxt exist.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  char folder[] = "/tmp/semap-manifest-fuzz-XXXXXX";
  if (!mkdtemp(folder)) std::abort();
  for (const char* name : {"model.onnx", "graph.pbtxt"}) std::ofstream(fs::path(folder) / name);
  manifest_file = fs::path(folder) / "manifest.json";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  semantics::ModelManifest m;
  try {
    m = semantics::parseManifest(fuzz::text(data, size), manifest_file);
  } catch (const std::runtime_error&) {
    return 0;
  }
  fuzz::check(m.input_width >= 8 && m.input_width <= 8192, "input.width out of range");
  fuzz::check(m.keep_aspect || (m.input_height >= 8 && m.input_height <= 8192),
              "input.height out of range");
  fuzz::check(m.size_multiple >= 1 && m.size_multiple <= 256, "size_multiple out of range");
  fuzz::check(std::isfinite(m.scale) && m.scale != 0, "input.scale not finite or 0");
  for (int c = 0; c < 3; ++c)
    fuzz::check(std::isfinite(m.mean[c]) && m.stddev[c] > 0 && std::isfinite(m.stddev[c]),
                "input.mean or input.std not usable");
  fuzz::check(!m.output_channels.empty(), "no output channels");
  fuzz::check(fs::is_regular_file(m.model_file), "the model file does not exist");
  fuzz::check(m.channelSet().size() == m.output_channels.size(), "channel set size");
  m.remapTo(m.class_set);  // throws (uncaught: a finding) when the manifest cannot be used
  for (const auto& [target, table] : m.remaps) m.remapTo(*builtinClassSet(target));
  return 0;
}

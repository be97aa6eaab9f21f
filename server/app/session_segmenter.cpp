#include "app/session_segmenter.h"

#include <stdexcept>

#include "semantics/dnn_segmenter.h"
#include "semantics/model_manifest.h"
#include "synth/simulated_segmenter.h"

namespace semap::app {

namespace fs = std::filesystem;

bool isSyntheticSequence(const fs::path& input) {
  return fs::is_directory(input / "labels") && fs::is_regular_file(input / "classes.json");
}

pipeline::SessionSegmenter makeSessionSegmenter(const pipeline::MappingOptions& o,
                                                const ClassSet* classes) {
  const fs::path input = o.run.input;
  if (o.simulated || (o.model.empty() && isSyntheticSequence(input))) {
    if (!fs::is_directory(input / "labels"))
      throw std::invalid_argument("the simulated CNN needs ground-truth labels in " +
                                  (input / "labels").string());
    ClassSet set = classes != nullptr   ? *classes
                   : !o.classes.empty() ? loadClassSet(o.classes)
                                        : loadClassSet((input / "classes.json").string());
    auto segmenter = synth::makeSimulatedSegmenter((input / "labels").string(), set);
    return {std::move(segmenter), std::move(set), "simulated"};
  }
  std::string model = o.model.empty() ? semantics::kDefaultModel : o.model;
  if (fs::exists(model)) model = fs::absolute(model).string();
  const semantics::ModelManifest manifest = semantics::findModel(model);
  ClassSet set = classes != nullptr  ? *classes
                 : o.classes.empty() ? manifest.class_set
                                     : loadClassSet(o.classes);
  auto segmenter = semantics::makeDnnSegmenter(manifest, set);
  return {std::move(segmenter), std::move(set), model};
}

pipeline::SessionSegmenter savedMapSegmenter(const pipeline::SavedMap& map,
                                             const std::string& model) {
  pipeline::MappingOptions options;
  options.run.input = map.input;
  options.model = model.empty() ? map.model : model;
  options.simulated = options.model == "simulated";
  if (options.simulated) options.model.clear();
  return makeSessionSegmenter(options, &map.classes);
}

}  // namespace semap::app

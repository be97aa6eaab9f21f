// `semap segment`: runs a segmentation model on images and writes, per image, the label PNG
// (class index in the target set), a colour overlay, and optionally the class probabilities.
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "core/media.h"
#include "semantics/dnn_segmenter.h"

namespace semap::app {
namespace fs = std::filesystem;
namespace {

struct SegmentArgs {
  std::string model = semantics::kDefaultModel;
  std::string classes;  // empty: the model's own set
  std::vector<std::string> inputs;
  std::string output;
  bool scores = false;
  bool quiet = false;
  semantics::DnnOptions dnn;
};

bool isImage(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".ppm" ||
         ext == ".pgm";
}

// Files as given; a directory contributes its images in name order.
std::vector<fs::path> expandInputs(const std::vector<std::string>& inputs) {
  std::vector<fs::path> files;
  for (const std::string& input : inputs) {
    if (fs::is_directory(input)) {
      std::vector<fs::path> found;
      for (const auto& entry : fs::directory_iterator(input))
        if (entry.is_regular_file() && isImage(entry.path())) found.push_back(entry.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) throw std::runtime_error("no images in directory " + input);
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(input)) {
      files.emplace_back(input);
    } else {
      throw std::runtime_error("no such file or directory: " + input);
    }
  }
  return files;
}

int runSegment(const SegmentArgs& a) {
  const semantics::ModelManifest manifest = semantics::findModel(a.model);
  const ClassSet target = a.classes.empty() ? manifest.class_set : loadClassSet(a.classes);
  const std::vector<fs::path> files = expandInputs(a.inputs);
  auto segmenter = semantics::makeDnnSegmenter(manifest, target, a.dnn);
  std::error_code ec;
  fs::create_directories(a.output, ec);
  if (ec) throw std::runtime_error("cannot create " + a.output + ": " + ec.message());

  double total_ms = 0;
  size_t done = 0;
  for (const fs::path& file : files) {
    const cv::Mat image = media::readImage(file, cv::IMREAD_COLOR);
    if (image.empty()) throw std::runtime_error("cannot read image " + file.string());
    const std::string stem = file.stem().string();
    const semantics::Segmentation result =
        segmenter->segment({image, static_cast<int64_t>(done), stem});
    const cv::Mat labels = semantics::argmaxLabels(result.scores);
    const fs::path out = fs::path(a.output);
    if (!media::writeImage(out / (stem + ".png"), labels) ||
        !media::writeImage(out / (stem + "_overlay.jpg"),
                           semantics::overlay(image, labels, target)))
      throw std::runtime_error("cannot write into " + a.output);
    if (a.scores) saveNpy(result.scores, out / (stem + ".npy"));
    total_ms += result.milliseconds;
    ++done;
    if (!a.quiet && (done % 20 == 0 || done == files.size()))
      std::cerr << "\rsemap segment: " << done << "/" << files.size() << std::flush;
  }
  if (!a.quiet) std::cerr << "\n";
  std::cout << nlohmann::json{{"model", segmenter->describe()},
                              {"class_set", target.name},
                              {"images", done},
                              {"ms_per_image", done ? total_ms / done : 0.0},
                              {"output", a.output}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

}  // namespace

Command addSegmentCommand(CLI::App& root) {
  auto a = std::make_shared<SegmentArgs>();
  CLI::App* app = root.add_subcommand("segment", "Segment images with a CNN into a class set");
  addVersionFlag(*app);
  app->add_option("images", a->inputs, "Images, or directories of images")->required();
  app->add_option("-o,--output", a->output, "Output directory: <stem>.png, <stem>_overlay.jpg")
      ->required();
  app->add_option("--model", a->model, "Model name (on the model search path) or manifest file")
      ->capture_default_str();
  app->add_option(
      "--classes", a->classes,
      "Target class set: nyu13, camvid11, cityscapes19 or a JSON file (default: the model's)");
  app->add_flag("--scores", a->scores,
                "Also write the probabilities, <stem>.npy (uint8, H x W x classes)");
  app->add_option("--backend", a->dnn.backend, "OpenCV DNN backend")
      ->capture_default_str()
      ->check(CLI::IsMember({"cpu", "vulkan"}));
  app->add_option("--input-width", a->dnn.input_width, "Override the network input width")
      ->check(CLI::Range(8, 8192));
  app->add_option("--input-height", a->dnn.input_height, "Override the network input height")
      ->check(CLI::Range(8, 8192));
  app->add_flag("-q,--quiet", a->quiet, "No progress on stderr");
  return {"segment", app, [a] { return runSegment(*a); }};
}

}  // namespace semap::app

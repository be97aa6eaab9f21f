// Segmenters: the post-processing maths on known logits, ENet on the real CamVid test set
// (the accuracy the acceptance asks for), refusal of broken models, precomputed scores, and
// the segmentation thread skipping what fails.
#include <gtest/gtest.h>

#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/paths.h"
#include "eval/label_metrics.h"
#include "semantics/dnn_segmenter.h"
#include "semantics/segmentation_worker.h"
#include "support/shared_data.h"
#include "support/temp_dir.h"

namespace semap::semantics {
namespace {
namespace fs = std::filesystem;

fs::path camvid() { return sharedDataDir() / "data" / "camvid"; }
fs::path enetWeights() { return sharedDataDir() / "models" / "enet-cityscapes" / "enet-model.net"; }

TEST(ScoresFromLogits, SoftmaxRemapAndRenormalise) {
  // Three channels: a (-> target 0), b (-> target 0), c (dropped); 1 x 3 x 1 x 2 logits.
  const ClassSet source{"s", {{"a", {}}, {"b", {}}, {"c", {}}}};
  const ClassSet target{"t", {{"a", {}}, {"q", {}}}};
  const ClassRemap remap(source, target, {{"a", "a"}, {"b", "a"}});
  const int dims[] = {1, 3, 1, 2};
  cv::Mat logits(4, dims, CV_32F);
  // Pixel 0: a and b equal, c huge: mapped mass tiny but all on target 0.
  // Pixel 1: only c: uniform... c dominates, a/b share the rest equally; still target 0.
  float* p = logits.ptr<float>();
  p[0] = 1.f, p[1] = 0.f;   // a
  p[2] = 1.f, p[3] = 0.f;   // b
  p[4] = 0.f, p[5] = 90.f;  // c
  const ScoreMap s = scoresFromLogits(logits, remap, 2, 1);
  EXPECT_EQ(s.pixel(0, 0)[0], 255);
  EXPECT_EQ(s.pixel(0, 0)[1], 0);
  // All mass on the dropped channel (exp(-90) underflows): no opinion, uniform.
  EXPECT_EQ(s.pixel(1, 0)[0], 128);
  EXPECT_EQ(s.pixel(1, 0)[1], 128);
  const cv::Mat labels = argmaxLabels(s);
  EXPECT_EQ(labels.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(labels.at<uint8_t>(0, 1), ClassSet::kVoid);  // no opinion: void
}

TEST(EnetOnCamvid, MeetsTheAccuracyOfThePlainOpenCvPipeline) {
  const fs::path dir = camvid();
  SEMAP_REQUIRE_SHARED(dir / "test", "CamVid's test split");
  SEMAP_REQUIRE_SHARED(enetWeights(), "ENet's weights");
  const ModelManifest manifest = findModel("enet-cityscapes");
  const ClassSet camvid11 = *builtinClassSet("camvid11");
  auto segmenter = makeDnnSegmenter(manifest, camvid11);
  eval::ConfusionMatrix confusion(camvid11.size());
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(dir / "test")) images.push_back(e.path());
  std::sort(images.begin(), images.end());
  ASSERT_EQ(images.size(), 233u);
  double ms = 0;
  for (const fs::path& image_file : images) {
    const cv::Mat image = cv::imread(image_file.string());
    const cv::Mat truth = cv::imread(
        (dir / "testannot" / (image_file.stem().string() + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty() || truth.empty()) << image_file;
    const Segmentation s = segmenter->segment({image, 0, image_file.stem().string()});
    ms += s.milliseconds;
    confusion.addImages(truth, argmaxLabels(s.scores));  // CamVid's void (11) is ignored
  }
  const eval::LabelMetrics metrics = eval::computeMetrics(confusion);
  nlohmann::json report = metrics.toJson(camvid11);
  report["model"] = segmenter->describe();
  report["ms_per_frame"] = ms / images.size();
  std::ofstream("enet_camvid_metrics.json") << report.dump(2) << "\n";
  std::cout << eval::formatMetricsTable(metrics, camvid11) << segmenter->describe() << ", "
            << ms / images.size() << " ms per frame\n";
  EXPECT_GE(metrics.pixel_avg, 0.65);
  EXPECT_GE(metrics.class_avg, 0.58);
}

class BrokenModels : public ::testing::Test {
 protected:
  void SetUp() override { SEMAP_REQUIRE_SHARED(enetWeights(), "ENet's weights"); }
  // The shipped ENet manifest, changed by `edit`, written into dir_.
  fs::path manifestWith(const std::function<void(nlohmann::json&)>& edit) {
    const ModelManifest enet = findModel("enet-cityscapes");
    nlohmann::json j = nlohmann::json::parse(std::ifstream(enet.manifest_file));
    j["files"]["model"] = enet.model_file.string();
    edit(j);
    const fs::path file = dir_ / "manifest.json";
    std::ofstream(file) << j.dump();
    return file;
  }

  std::string errorOf(const fs::path& manifest) {
    try {
      makeDnnSegmenter(loadManifest(manifest), *builtinClassSet("camvid11"));
    } catch (const std::exception& e) {
      return e.what();
    }
    return "no error";
  }

  test::TempDir dir_{"broken"};
};

TEST_F(BrokenModels, WrongChannelCountIsNamed) {
  const fs::path m = manifestWith([](nlohmann::json& j) { j["output_channels"].erase(0); });
  const std::string error = errorOf(m);
  EXPECT_NE(error.find("outputs 20 channels"), std::string::npos) << error;
  EXPECT_NE(error.find("lists 19"), std::string::npos) << error;
}

TEST_F(BrokenModels, CorruptWeightsAreNamed) {
  std::ofstream(dir_ / "corrupt.net", std::ios::binary) << std::string(4096, '\x7f');
  const fs::path m = manifestWith(
      [&](nlohmann::json& j) { j["files"]["model"] = (dir_ / "corrupt.net").string(); });
  const std::string error = errorOf(m);
  EXPECT_NE(error.find("cannot read"), std::string::npos) << error;
  EXPECT_NE(error.find("corrupt.net"), std::string::npos) << error;
}

TEST(SegmentationWorker, SkipsAndCountsFramesThatFail) {
  const test::TempDir dir("worker");
  const ClassSet set{"two", {{"a", {}}, {"b", {}}}};
  for (int i : {0, 1, 3}) {
    ScoreMap s(4, 3, 2);
    s.pixel(0, 0)[1] = static_cast<uint8_t>(i);
    saveNpy(s, dir / ("f" + std::to_string(i) + ".npy"));
  }
  std::mutex mutex;
  std::vector<SegmentationWorker::Result> results;
  {
    SegmentationWorker worker(
        makePrecomputedSegmenter(dir.path().string(), set),
        [&](SegmentationWorker::Result r) {
          std::lock_guard lock(mutex);
          results.push_back(std::move(r));
        },
        2);
    for (int i = 0; i < 4; ++i)
      EXPECT_TRUE(worker.submit({cv::Mat(3, 4, CV_8UC3), i, "f" + std::to_string(i)}));
    worker.finish();
    EXPECT_FALSE(worker.submit({cv::Mat(), 9, "late"}));
    EXPECT_EQ(worker.stats().segmented, 3u);
    EXPECT_EQ(worker.stats().failed, 1u);
  }
  ASSERT_EQ(results.size(), 4u);  // in submission order: one worker thread
  EXPECT_FALSE(results[2].segmentation);
  EXPECT_NE(results[2].error.find("f2.npy"), std::string::npos) << results[2].error;
  EXPECT_EQ(results[3].segmentation->scores.pixel(0, 0)[1], 3);
  // Scores of the wrong size for the image are refused too.
  auto precomputed = makePrecomputedSegmenter(dir.path().string(), set);
  EXPECT_THROW(precomputed->segment({cv::Mat(5, 5, CV_8UC3), 0, "f0"}), std::runtime_error);
}

}  // namespace
}  // namespace semap::semantics

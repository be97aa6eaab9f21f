// A written sequence is complete and readable: TUM lists, ground truth, calibration, classes,
// depth scale, labels, video; bad output directories are refused.
#include "synth/sequence_writer.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "eval/trajectory_io.h"
#include "support/temp_dir.h"

namespace semap::synth {
namespace {
namespace fs = std::filesystem;

class SequenceWriterTest : public ::testing::Test {
 protected:
  static SequenceOptions small() {
    SequenceOptions o;
    o.frames = 6;
    o.camera = PinholeCamera::fromFieldOfView(160, 120, 62.7);
    o.scores_every = 5;
    return o;
  }

  test::TempDir dir_{"seq"};
};

TEST_F(SequenceWriterTest, WritesTheTumLayout) {
  int calls = 0;
  const SequenceSummary summary = writeSequence(small(), dir_, [&](int done, int total) {
    EXPECT_EQ(done, ++calls);
    EXPECT_EQ(total, 6);
  });
  EXPECT_EQ(calls, 6);
  for (const char* f : {"rgb.txt", "depth.txt", "groundtruth.txt", "calib.json", "classes.json",
                        "sequence.json", "rgb/000005.png", "depth/000000.png", "labels/000003.png",
                        "scores/000000.npy", "scores/000005.npy"})
    EXPECT_TRUE(fs::exists(dir_ / f)) << f;
  EXPECT_FALSE(fs::exists(dir_ / "scores/000001.npy"));

  const auto poses = eval::readTumTrajectory(dir_ / "groundtruth.txt");
  ASSERT_EQ(poses.size(), 6u);
  EXPECT_NEAR(poses[3].t_s, 0.1, 1e-9);
  std::ifstream rgb(dir_ / "rgb.txt");
  std::string line;
  int entries = 0;
  while (std::getline(rgb, line))
    if (!line.empty() && line[0] != '#') ++entries;
  EXPECT_EQ(entries, 6);

  const auto calib = nlohmann::json::parse(std::ifstream(dir_ / "calib.json"));
  EXPECT_EQ(calib["width"], 160);
  EXPECT_EQ(calib["distortion"].size(), 5u);
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(dir_ / "classes.json"))["name"], "nyu13");

  const cv::Mat depth = cv::imread((dir_ / "depth/000000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_16U);
  double lo, hi;
  cv::minMaxLoc(depth, &lo, &hi);
  EXPECT_GT(lo, 0.5 * 5000);  // the room is a closed box: every pixel is 0.5-7 m away
  EXPECT_LT(hi, 7.5 * 5000);
  const cv::Mat labels = cv::imread((dir_ / "labels/000000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(labels.type(), CV_8U);
  cv::minMaxLoc(labels, &lo, &hi);
  EXPECT_LT(hi, 13);

  ASSERT_FALSE(summary.video_file.empty());
  cv::VideoCapture video((dir_ / summary.video_file).string());
  ASSERT_TRUE(video.isOpened()) << summary.video_file;
  int frames = 0;
  for (cv::Mat f; video.read(f);) ++frames;
  EXPECT_EQ(frames, 6);
}

TEST_F(SequenceWriterTest, RefusesANonEmptyOrUnwritableDirectory) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "precious.txt") << "keep me";
  EXPECT_THROW(writeSequence(small(), dir_), std::invalid_argument);
  EXPECT_TRUE(fs::exists(dir_ / "precious.txt"));
  EXPECT_THROW(writeSequence(small(), "/proc/semap-cannot-write-here"), std::exception);
  SequenceOptions zero = small();
  zero.frames = 0;
  EXPECT_THROW(writeSequence(zero, dir_ / "sub"), std::invalid_argument);
}

}  // namespace
}  // namespace semap::synth

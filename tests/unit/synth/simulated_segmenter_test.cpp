// The simulated CNN behind the segmenter interface: it segments a frame by its label image.
#include "synth/simulated_segmenter.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "support/temp_dir.h"

namespace semap::synth {
namespace {

using semantics::Segmentation;

TEST(SimulatedSegmenter, ReadsTheFramesLabels) {
  const test::TempDir dir("simseg");
  cv::Mat labels(60, 80, CV_8U, cv::Scalar(2));
  labels(cv::Rect(0, 0, 40, 60)).setTo(5);
  cv::imwrite((dir / "000000.png").string(), labels);
  auto segmenter = makeSimulatedSegmenter(dir.path().string(), *builtinClassSet("nyu13"));
  const Segmentation s = segmenter->segment({cv::Mat(60, 80, CV_8UC3), 0, "000000"});
  EXPECT_EQ(s.scores.width, 80);
  EXPECT_EQ(s.scores.classes, 13);
  EXPECT_THROW(segmenter->segment({cv::Mat(), 1, "000001"}), std::runtime_error);
  EXPECT_THROW(makeSimulatedSegmenter((dir / "nothing").string(), *builtinClassSet("nyu13")),
               std::runtime_error);
}

}  // namespace
}  // namespace semap::synth

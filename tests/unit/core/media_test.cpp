// Images and videos through the media plugin (core/media.h): what is written reads back, bad
// input gives an empty image or no reader, and the plugin is loaded only by the first use.
#include "core/media.h"

#include <gtest/gtest.h>
#include <link.h>

#include <fstream>
#include <string_view>

#include "support/temp_dir.h"

namespace semap::media {
namespace {

// Whether the plugin is among the process's loaded objects.
bool pluginLoaded() {
  bool found = false;
  ::dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* data) {
        if (std::string_view(info->dlpi_name).ends_with("/libsemap_media.so"))
          *static_cast<bool*>(data) = true;
        return 0;
      },
      &found);
  return found;
}

cv::Mat pattern(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(uint8_t(x * 4), uint8_t(y * 4), uint8_t(x ^ y));
  return image;
}

// First in this binary's order: nothing before it has touched an image.
TEST(Media, ThePluginLoadsOnFirstUse) {
  EXPECT_FALSE(pluginLoaded());
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(encodeImage(".png", pattern(8, 8), bytes));
  EXPECT_TRUE(pluginLoaded());
}

TEST(Media, ImagesRoundTripLosslessly) {
  test::TempDir dir("media");
  const cv::Mat image = pattern(40, 30);
  ASSERT_TRUE(writeImage(dir.path() / "a.png", image));
  const cv::Mat back = readImage(dir.path() / "a.png");
  ASSERT_EQ(back.size(), image.size());
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0);
  // 16-bit single channel (depth images) kept as they are with IMREAD_UNCHANGED.
  cv::Mat depth(10, 12, CV_16U, cv::Scalar(40000));
  ASSERT_TRUE(writeImage(dir.path() / "d.png", depth));
  const cv::Mat depth_back = readImage(dir.path() / "d.png", cv::IMREAD_UNCHANGED);
  EXPECT_EQ(depth_back.type(), CV_16U);
  EXPECT_EQ(cv::norm(depth_back, depth, cv::NORM_INF), 0.0);
  // In memory: a JPEG at the quality asked, decoded to the same size.
  std::vector<uint8_t> low, high;
  ASSERT_TRUE(encodeImage(".jpg", image, low, {cv::IMWRITE_JPEG_QUALITY, 20}));
  ASSERT_TRUE(encodeImage(".jpg", image, high, {cv::IMWRITE_JPEG_QUALITY, 95}));
  EXPECT_LT(low.size(), high.size());
  EXPECT_EQ(decodeImage(high).size(), image.size());
}

TEST(Media, BadInputIsEmptyNotAnError) {
  test::TempDir dir("media");
  EXPECT_TRUE(readImage(dir.path() / "missing.png").empty());
  std::ofstream(dir.path() / "junk.png") << "not an image";
  EXPECT_TRUE(readImage(dir.path() / "junk.png").empty());
  const std::vector<uint8_t> junk = {1, 2, 3, 4};
  EXPECT_TRUE(decodeImage(junk).empty());
  EXPECT_TRUE(decodeImage({}).empty());
  EXPECT_FALSE(writeImage(dir.path() / "no" / "such" / "dir.png", pattern(4, 4)));
  EXPECT_EQ(openVideo((dir.path() / "missing.avi").string(), cv::CAP_FFMPEG), nullptr);
  EXPECT_EQ(openVideoWriter(dir.path() / "no" / "such.avi", cv::CAP_OPENCV_MJPEG,
                            fourcc('M', 'J', 'P', 'G'), 10, {32, 24}),
            nullptr);
}

TEST(Media, AVideoWrittenReadsBackFrameByFrame) {
  test::TempDir dir("media");
  const std::filesystem::path file = dir.path() / "v.avi";
  {
    std::unique_ptr<VideoWriter> writer =
        openVideoWriter(file, cv::CAP_OPENCV_MJPEG, fourcc('M', 'J', 'P', 'G'), 12, {64, 48});
    ASSERT_NE(writer, nullptr);
    for (int i = 0; i < 6; ++i) writer->write(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(40 * i)));
  }  // closing finishes the file
  std::unique_ptr<VideoReader> reader = openVideo(file.string(), cv::CAP_FFMPEG);
  ASSERT_NE(reader, nullptr);
  EXPECT_EQ(reader->get(cv::CAP_PROP_FRAME_WIDTH), 64);
  EXPECT_NEAR(reader->get(cv::CAP_PROP_FPS), 12, 0.01);
  cv::Mat frame;
  int frames = 0;
  while (reader->read(frame)) {
    EXPECT_NEAR(cv::mean(frame)[0], 40 * frames, 3) << "frame " << frames;
    ++frames;
  }
  EXPECT_EQ(frames, 6);
  EXPECT_EQ(fourcc('M', 'J', 'P', 'G'), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
}

}  // namespace
}  // namespace semap::media

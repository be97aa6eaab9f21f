// Inputs: image folders, TUM folders and videos open in order with timestamps; calibration
// from presets, files and calib.json beside the input; bad inputs fail with the reason.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/calibration.h"
#include "core/rectifier.h"
#include "slam/frame_source.h"
#include "support/temp_dir.h"

namespace semap::slam {
namespace {

namespace fs = std::filesystem;

cv::Mat pattern(int width, int height, int seed) {
  cv::Mat image(height, width, CV_8UC3);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));
  image.at<cv::Vec3b>(0, 0) = cv::Vec3b(static_cast<uchar>(seed), 0, 0);
  return image;
}

void writeText(const fs::path& file, const std::string& text) { std::ofstream(file) << text; }

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(FrameSource, ImageFolderInNameOrder) {
  const test::TempDir dir("semap-images");
  for (int i : {2, 0, 1}) {
    std::string name = "f";  // (one append at a time: GCC 12's -Wrestrict misfires on a + b + c)
    name += std::to_string(i);
    name += ".png";
    cv::imwrite((dir.path() / name).string(), pattern(64, 48, i));
  }
  writeText(dir.path() / "notes.txt", "not an image");
  auto source = openFrameSource(dir.path());
  EXPECT_EQ(source->frameCount(), 3);
  EXPECT_EQ(source->frameSize(), cv::Size(64, 48));
  for (int i = 0; i < 3; ++i) {
    auto f = source->next();
    ASSERT_TRUE(f);
    EXPECT_EQ(f->index, i);
    EXPECT_DOUBLE_EQ(f->timestamp, i / 30.0);
    EXPECT_EQ(f->image.at<cv::Vec3b>(0, 0)[0], i);
  }
  EXPECT_FALSE(source->next());
}

TEST(FrameSource, TumFolderWithTimestamps) {
  const test::TempDir dir("semap-tum");
  fs::create_directories(dir.path() / "rgb");
  cv::imwrite((dir.path() / "rgb/a.png").string(), pattern(32, 32, 1));
  cv::imwrite((dir.path() / "rgb/b.png").string(), pattern(32, 32, 2));
  writeText(dir.path() / "rgb.txt",
            "# comment\n1305031102.175304 rgb/a.png\n1305031102.211214 rgb/b.png\n");
  auto source = openFrameSource(dir.path());
  EXPECT_EQ(source->frameCount(), 2);
  EXPECT_DOUBLE_EQ(source->next()->timestamp, 1305031102.175304);
  EXPECT_EQ(source->next()->image.at<cv::Vec3b>(0, 0)[0], 2);
}

TEST(FrameSource, VideoFramesInOrder) {
  const test::TempDir dir("semap-video");
  const fs::path file = dir.path() / "clip.avi";
  cv::VideoWriter writer(file.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                         cv::Size(64, 48));
  ASSERT_TRUE(writer.isOpened());
  for (int i = 0; i < 5; ++i) writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(40 * i)));
  writer.release();
  auto source = openFrameSource(file);
  int n = 0;
  while (auto f = source->next()) {
    EXPECT_EQ(f->index, n);
    EXPECT_NEAR(f->timestamp, n / 25.0, 1e-9);
    EXPECT_NEAR(f->image.at<cv::Vec3b>(10, 10)[1], 40 * n, 6);
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST(FrameSource, BadInputsSayWhy) {
  const test::TempDir dir("semap-bad");
  EXPECT_NE(errorOf([&] { openFrameSource(dir.path() / "missing.mp4"); }).find("no such file"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { openFrameSource(dir.path()); }).find("without images"),
            std::string::npos);
  writeText(dir.path() / "text.mp4", "this is not a video");
  EXPECT_NE(errorOf([&] { openFrameSource(dir.path() / "text.mp4"); }).find("not a video"),
            std::string::npos);
}

TEST(Calibration, PresetsFilesAndTheAssumedDefault) {
  const test::TempDir dir("semap-calib");
  const Calibration fr1 = resolveCalibration("tum-fr1", dir.path(), 640, 480);
  EXPECT_DOUBLE_EQ(fr1.camera.fx, 517.3);
  EXPECT_TRUE(fr1.camera.hasDistortion());
  EXPECT_FALSE(fr1.assumed);

  const Calibration assumed = resolveCalibration("", dir.path(), 384, 288);
  EXPECT_TRUE(assumed.assumed);
  EXPECT_NEAR(assumed.camera.fx, 192.0 / std::tan(M_PI / 6), 1e-9);  // 60 degrees across

  writeText(dir.path() / "calib.json",
            R"({"width": 320, "height": 240, "fx": 300, "fy": 300, "cx": 160, "cy": 120})");
  const Calibration beside = resolveCalibration("", dir.path(), 320, 240);
  EXPECT_FALSE(beside.assumed);
  EXPECT_DOUBLE_EQ(beside.camera.fx, 300);
  EXPECT_NE(errorOf([&] { resolveCalibration("", dir.path(), 640, 480); }).find("320x240"),
            std::string::npos);
  writeText(dir.path() / "bad.json",
            R"({"width": 320, "height": 240, "fx": -300, "fy": 300, "cx": 160, "cy": 120})");
  EXPECT_NE(errorOf([&] {
              resolveCalibration((dir.path() / "bad.json").string(), dir.path(), 320, 240);
            }).find("focal"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { resolveCalibration("tum-fr9", dir.path(), 640, 480); }).find("preset"),
            std::string::npos);
}

TEST(Rectifier, UndistortsAndCropsToMultiplesOf16) {
  PinholeCamera camera = PinholeCamera::fromFieldOfView(650, 490, 60);
  camera.distortion = {-0.2, 0.05, 0, 0, 0};
  const Rectifier rectifier(camera);
  EXPECT_EQ(rectifier.outputCamera().width, 640);
  EXPECT_EQ(rectifier.outputCamera().height, 480);
  EXPECT_FALSE(rectifier.outputCamera().hasDistortion());
  // A point seen through the distortion lands where the pinhole model puts it.
  const Eigen::Vector3d p(0.4, -0.3, 2.0);
  const PinholeCamera& out = rectifier.outputCamera();
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const double radial = 1 + camera.distortion[0] * r2 + camera.distortion[1] * r2 * r2;
  cv::Mat image(490, 650, CV_8UC3, cv::Scalar::all(0));
  const cv::Point seen(static_cast<int>(std::lround(camera.fx * x * radial + camera.cx)),
                       static_cast<int>(std::lround(camera.fy * y * radial + camera.cy)));
  cv::circle(image, seen, 3, cv::Scalar::all(255), cv::FILLED);
  cv::Mat colour, grey;
  rectifier.rectify(image, colour, grey);
  const cv::Moments m = cv::moments(grey);  // the dot's centroid
  const Eigen::Vector2d expected = out.project(p);
  EXPECT_NEAR(m.m10 / m.m00, expected.x(), 0.5);
  EXPECT_NEAR(m.m01 / m.m00, expected.y(), 0.5);
  EXPECT_NE(
      errorOf([&] { rectifier.rectify(cv::Mat(100, 100, CV_8UC3), colour, grey); }).find("650x490"),
      std::string::npos);
}

}  // namespace
}  // namespace semap::slam

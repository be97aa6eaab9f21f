#include "slam/board_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace semap::slam {
namespace {

// A view's corners as a point in a space where views far apart look different: the board's
// centre, its size and the direction of its first row in the image.
cv::Vec4f signature(const std::vector<cv::Point2f>& corners, int columns) {
  cv::Point2f centre(0, 0);
  for (const cv::Point2f& c : corners) centre += c;
  centre *= 1.0f / static_cast<float>(corners.size());
  const cv::Point2f row = corners[static_cast<size_t>(columns - 1)] - corners[0];
  const float size = std::sqrt(row.dot(row));
  return {centre.x, centre.y, size, std::atan2(row.y, row.x) * size};
}

// Up to `count` views, each in turn the one farthest from those already kept (farthest-point
// sampling over signatures), starting from the first.
std::vector<size_t> spreadViews(const std::vector<cv::Vec4f>& signatures, size_t count) {
  std::vector<size_t> kept;
  if (signatures.empty()) return kept;
  std::vector<double> distance(signatures.size(), std::numeric_limits<double>::infinity());
  size_t next = 0;
  while (kept.size() < std::min(count, signatures.size())) {
    kept.push_back(next);
    for (size_t i = 0; i < signatures.size(); ++i)
      distance[i] = std::min(distance[i], cv::norm(signatures[i] - signatures[next]));
    next =
        static_cast<size_t>(std::max_element(distance.begin(), distance.end()) - distance.begin());
  }
  return kept;
}

}  // namespace

void BoardCalibrationOptions::validate() const {
  if (columns < 2 || rows < 2)
    throw std::invalid_argument("--board needs at least 2x2 inner corners");
  if (columns == rows)
    throw std::invalid_argument("--board must not be square (" + std::to_string(columns) + "x" +
                                std::to_string(rows) + "): its orientation would be ambiguous");
  if (!(square_m > 0)) throw std::invalid_argument("--square must be positive");
  if (every < 1) throw std::invalid_argument("--every must be at least 1");
  if (min_views < 3 || max_views < min_views)
    throw std::invalid_argument("--max-views must be at least the minimum of views (3 or more)");
}

BoardCalibration calibrateFromBoard(FrameSource& source, const BoardCalibrationOptions& options,
                                    const std::function<void(int, int)>& progress) {
  options.validate();
  const cv::Size pattern(options.columns, options.rows);
  std::vector<std::vector<cv::Point2f>> found;
  std::vector<cv::Vec4f> signatures;
  BoardCalibration result;
  cv::Mat grey;
  while (auto frame = source.next()) {
    ++result.frames_read;
    if (progress) progress(result.frames_read, source.frameCount());
    if (frame->index % options.every != 0) continue;
    cv::cvtColor(frame->image, grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(
            grey, pattern, corners,
            cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK))
      continue;
    cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.01));
    signatures.push_back(signature(corners, options.columns));
    found.push_back(std::move(corners));
  }
  result.boards_found = static_cast<int>(found.size());
  if (result.boards_found < options.min_views)
    throw std::runtime_error(
        "the " + std::to_string(options.columns) + "x" + std::to_string(options.rows) +
        " board was found in " + std::to_string(result.boards_found) + " of " +
        std::to_string(result.frames_read) + " frames; at least " +
        std::to_string(options.min_views) + " views are needed (is --board its inner corners?)");

  std::vector<cv::Point3f> board;
  for (int r = 0; r < options.rows; ++r)
    for (int c = 0; c < options.columns; ++c)
      board.emplace_back(static_cast<float>(c * options.square_m),
                         static_cast<float>(r * options.square_m), 0.0f);
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const size_t i : spreadViews(signatures, static_cast<size_t>(options.max_views)))
    image_points.push_back(found[i]);
  const std::vector<std::vector<cv::Point3f>> object_points(image_points.size(), board);
  result.views_used = static_cast<int>(image_points.size());

  const cv::Size size = source.frameSize();
  cv::Mat k, distortion;
  std::vector<cv::Mat> rotations, translations;
  result.rms_px = cv::calibrateCamera(object_points, image_points, size, k, distortion, rotations,
                                      translations, options.fit_k3 ? 0 : cv::CALIB_FIX_K3);
  PinholeCamera& camera = result.camera;
  camera.width = size.width;
  camera.height = size.height;
  camera.fx = k.at<double>(0, 0);
  camera.fy = k.at<double>(1, 1);
  camera.cx = k.at<double>(0, 2);
  camera.cy = k.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) camera.distortion[static_cast<size_t>(i)] = distortion.at<double>(i);
  camera.validate();
  return result;
}

}  // namespace semap::slam

#include "slam/board_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>
#include <string>

namespace semap::slam {
namespace {

// One view of the board: its corners in the image and on the board (metres, z = 0).
struct BoardView {
  std::vector<cv::Point2f> image;
  std::vector<cv::Point3f> board;
};

// A view as a point in a space where views far apart look different: where the board's centre
// lands in the image, how long its first row looks and which way that row points. Through the
// board-to-image homography, so a partial ChArUco view reads like a whole one.
cv::Vec4f signature(const BoardView& view, cv::Point2f centre, float width) {
  std::vector<cv::Point2f> plane;
  for (const cv::Point3f& p : view.board) plane.emplace_back(p.x, p.y);
  const cv::Mat h = cv::findHomography(plane, view.image);
  if (h.empty()) return {0, 0, 0, 0};
  std::vector<cv::Point2f> in = {centre, {0, 0}, {width, 0}}, out;
  cv::perspectiveTransform(in, out, h);
  const cv::Point2f row = out[2] - out[1];
  const float size = std::sqrt(row.dot(row));
  return {out[0].x, out[0].y, size, std::atan2(row.y, row.x) * size};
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

const std::vector<std::pair<std::string, int>>& dictionaries() {
  using namespace cv::aruco;
  static const std::vector<std::pair<std::string, int>> names = {
      {"4X4_50", DICT_4X4_50},
      {"4X4_100", DICT_4X4_100},
      {"4X4_250", DICT_4X4_250},
      {"4X4_1000", DICT_4X4_1000},
      {"5X5_50", DICT_5X5_50},
      {"5X5_100", DICT_5X5_100},
      {"5X5_250", DICT_5X5_250},
      {"5X5_1000", DICT_5X5_1000},
      {"6X6_50", DICT_6X6_50},
      {"6X6_100", DICT_6X6_100},
      {"6X6_250", DICT_6X6_250},
      {"6X6_1000", DICT_6X6_1000},
      {"7X7_50", DICT_7X7_50},
      {"7X7_100", DICT_7X7_100},
      {"7X7_250", DICT_7X7_250},
      {"7X7_1000", DICT_7X7_1000},
      {"ARUCO_ORIGINAL", DICT_ARUCO_ORIGINAL},
      {"APRILTAG_16h5", DICT_APRILTAG_16h5},
      {"APRILTAG_25h9", DICT_APRILTAG_25h9},
      {"APRILTAG_36h10", DICT_APRILTAG_36h10},
      {"APRILTAG_36h11", DICT_APRILTAG_36h11}};
  return names;
}

// Finds the board in grey frames and says where its centre and first row lie on it.
class BoardFinder {
 public:
  explicit BoardFinder(const BoardCalibrationOptions& o) : options_(o) {
    const auto square = static_cast<float>(o.square_m);
    if (o.kind == BoardKind::kChessboard) {
      for (int r = 0; r < o.rows; ++r)
        for (int c = 0; c < o.columns; ++c)
          chessboard_.emplace_back(static_cast<float>(c) * square, static_cast<float>(r) * square,
                                   0.0f);
      centre_ = {static_cast<float>(o.columns - 1) * square / 2,
                 static_cast<float>(o.rows - 1) * square / 2};
      width_ = static_cast<float>(o.columns - 1) * square;
    } else {
      charuco_ = cv::aruco::CharucoBoard::create(
          o.columns, o.rows, square,
          static_cast<float>(o.marker_m > 0 ? o.marker_m : 0.75 * o.square_m),
          cv::aruco::getPredefinedDictionary(arucoDictionary(o.dictionary)));
      centre_ = {static_cast<float>(o.columns) * square / 2,
                 static_cast<float>(o.rows) * square / 2};
      width_ = static_cast<float>(o.columns) * square;
    }
  }

  std::optional<BoardView> find(const cv::Mat& grey) const {
    return charuco_ ? findCharuco(grey) : findChessboard(grey);
  }
  cv::Vec4f signatureOf(const BoardView& view) const { return signature(view, centre_, width_); }

 private:
  std::optional<BoardView> findChessboard(const cv::Mat& grey) const {
    BoardView view;
    if (!cv::findChessboardCorners(
            grey, cv::Size(options_.columns, options_.rows), view.image,
            cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK))
      return std::nullopt;
    cv::cornerSubPix(grey, view.image, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.01));
    view.board = chessboard_;
    return view;
  }

  // The markers, then the chessboard corners between them (each from the homography of the
  // markers round it, refined to sub-pixel by OpenCV).
  std::optional<BoardView> findCharuco(const cv::Mat& grey) const {
    std::vector<std::vector<cv::Point2f>> markers;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(grey, charuco_->dictionary, markers, marker_ids);
    if (marker_ids.empty()) return std::nullopt;
    BoardView view;
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(markers, marker_ids, grey, charuco_, view.image, ids);
    if (static_cast<int>(ids.size()) < options_.min_corners) return std::nullopt;
    for (const int id : ids)
      view.board.push_back(charuco_->chessboardCorners[static_cast<size_t>(id)]);
    return view;
  }

  BoardCalibrationOptions options_;
  std::vector<cv::Point3f> chessboard_;
  cv::Ptr<cv::aruco::CharucoBoard> charuco_;
  cv::Point2f centre_;
  float width_ = 0;
};

// "Board 9x6" or "ChArUco board 10x8" for messages.
std::string boardName(const BoardCalibrationOptions& o) {
  return (o.kind == BoardKind::kCharuco ? "ChArUco board " : "") + std::to_string(o.columns) + "x" +
         std::to_string(o.rows) + (o.kind == BoardKind::kCharuco ? "" : " board");
}

}  // namespace

int arucoDictionary(const std::string& name) {
  for (const auto& [known, id] : dictionaries())
    if (known == name) return id;
  std::string list;
  for (const auto& entry : dictionaries()) list += (list.empty() ? "" : ", ") + entry.first;
  throw std::invalid_argument("unknown ArUco dictionary '" + name + "' (known: " + list + ")");
}

void BoardCalibrationOptions::validate() const {
  if (kind == BoardKind::kChessboard) {
    if (columns < 2 || rows < 2)
      throw std::invalid_argument("--board needs at least 2x2 inner corners");
    if (columns == rows)
      throw std::invalid_argument("--board must not be square (" + std::to_string(columns) + "x" +
                                  std::to_string(rows) + "): its orientation would be ambiguous");
  } else {
    if (columns < 3 || rows < 3)
      throw std::invalid_argument("--charuco needs at least 3x3 squares");
    if (!(marker_m >= 0) || marker_m >= square_m)
      throw std::invalid_argument("--marker must be smaller than --square");
    arucoDictionary(dictionary);
    if (min_corners < 4) throw std::invalid_argument("min_corners must be at least 4");
  }
  if (!(square_m > 0)) throw std::invalid_argument("--square must be positive");
  if (every < 1) throw std::invalid_argument("--every must be at least 1");
  if (min_views < 3 || max_views < min_views)
    throw std::invalid_argument("--max-views must be at least the minimum of views (3 or more)");
}

BoardCalibration calibrateFromBoard(FrameSource& source, const BoardCalibrationOptions& options,
                                    const std::function<void(int, int)>& progress) {
  options.validate();
  const BoardFinder finder(options);
  std::vector<BoardView> found;
  std::vector<cv::Vec4f> signatures;
  BoardCalibration result;
  cv::Mat grey;
  while (auto frame = source.next()) {
    ++result.frames_read;
    if (progress) progress(result.frames_read, source.frameCount());
    if (frame->index % options.every != 0) continue;
    cv::cvtColor(frame->image, grey, cv::COLOR_BGR2GRAY);
    std::optional<BoardView> view = finder.find(grey);
    if (!view) continue;
    signatures.push_back(finder.signatureOf(*view));
    found.push_back(std::move(*view));
  }
  result.boards_found = static_cast<int>(found.size());
  if (result.boards_found < options.min_views)
    throw std::runtime_error("the " + boardName(options) + " was found in " +
                             std::to_string(result.boards_found) + " of " +
                             std::to_string(result.frames_read) + " frames; at least " +
                             std::to_string(options.min_views) + " views are needed (" +
                             (options.kind == BoardKind::kCharuco
                                  ? "are --charuco its squares and --dictionary its markers'?)"
                                  : "is --board its inner corners?)"));

  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::vector<cv::Point3f>> object_points;
  for (const size_t i : spreadViews(signatures, static_cast<size_t>(options.max_views))) {
    image_points.push_back(found[i].image);
    object_points.push_back(found[i].board);
  }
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

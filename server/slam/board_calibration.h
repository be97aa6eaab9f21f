// A camera's intrinsics from a clip of a printed board (`semap calibrate`): a chessboard, whose
// inner corners OpenCV finds and refines to sub-pixel, or a ChArUco board (a chessboard with
// ArUco markers in its white squares), whose corners are found from the markers round them, so
// that a view of part of the board counts too. calibrateCamera fits the focal lengths,
// principal point and the radial-tangential distortion (k1, k2, p1, p2; k3 only on request,
// as a short clip cannot hold it). The views kept are the ones that differ most, so a clip that
// lingers on one pose does not outvote the rest.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "slam/frame_source.h"

namespace semap::slam {

enum class BoardKind { kChessboard, kCharuco };

struct BoardCalibrationOptions {  // not JSON: the flags of `semap calibrate`
  BoardKind kind = BoardKind::kChessboard;
  // A chessboard: its inner corners along the board's rows and columns. A ChArUco board: its
  // squares (OpenCV's squaresX and squaresY), as printed.
  int columns = 9;
  int rows = 6;
  double square_m = 0.025;
  double marker_m = 0;                // ChArUco: a marker's side; 0 = three quarters of the square
  std::string dictionary = "4X4_50";  // ChArUco: OpenCV's predefined dictionary, less DICT_
  int every = 3;                      // look for the board in every n-th frame
  int max_views = 40;                 // views calibrateCamera fits at most
  int min_views = 6;                  // fewer boards found than this is an error
  // ChArUco: corners a view needs to count (a partial board still constrains the lens).
  int min_corners = 8;
  bool fit_k3 = false;    // the sixth-order radial term
  void validate() const;  // throws std::invalid_argument naming the bad field
};

struct BoardCalibration {
  PinholeCamera camera;
  double rms_px = 0;  // reprojection error over every corner used
  int frames_read = 0;
  // Frames where the board was found: the whole chessboard, or min_corners ChArUco corners.
  int boards_found = 0;
  int views_used = 0;
};

// OpenCV's predefined ArUco dictionary of that name ("4X4_50", "APRILTAG_36h11": its enum less
// DICT_), or std::invalid_argument listing the names.
int arucoDictionary(const std::string& name);

// Throws std::runtime_error saying why when the board is found in too few frames (with how
// many it was found in).
BoardCalibration calibrateFromBoard(FrameSource& source, const BoardCalibrationOptions& options,
                                    const std::function<void(int, int)>& progress = {});

}  // namespace semap::slam

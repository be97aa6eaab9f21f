// A camera's intrinsics from a clip of a printed chessboard (`semap calibrate`): OpenCV finds
// the board's inner corners in frames spread over the clip, refines them to sub-pixel, and
// calibrateCamera fits the focal lengths, principal point and the radial-tangential distortion
// (k1, k2, p1, p2; k3 only on request, as a short clip cannot hold it). The views kept are the
// ones that differ most, so a clip that lingers on one pose does not outvote the rest.
#pragma once

#include <functional>
#include <vector>

#include "core/camera.h"
#include "slam/frame_source.h"

namespace semap::slam {

struct BoardCalibrationOptions {  // not JSON: the flags of `semap calibrate`
  int columns = 9;                // inner corners along the board's rows
  int rows = 6;                   // inner corners along its columns
  double square_m = 0.025;
  int every = 3;          // look for the board in every n-th frame
  int max_views = 40;     // views calibrateCamera fits at most
  int min_views = 6;      // fewer boards found than this is an error
  bool fit_k3 = false;    // the sixth-order radial term
  void validate() const;  // throws std::invalid_argument naming the bad field
};

struct BoardCalibration {
  PinholeCamera camera;
  double rms_px = 0;  // reprojection error over every corner used
  int frames_read = 0;
  int boards_found = 0;  // frames where the whole board was found
  int views_used = 0;
};

// Throws std::runtime_error saying why when the board is found in too few frames (with how
// many it was found in).
BoardCalibration calibrateFromBoard(FrameSource& source, const BoardCalibrationOptions& options,
                                    const std::function<void(int, int)>& progress = {});

}  // namespace semap::slam

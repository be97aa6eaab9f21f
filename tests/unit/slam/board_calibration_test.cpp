// `semap calibrate`'s core on rendered clips of the synthetic board, waved about as one does:
// the intrinsics it finds are the renderer's, within 1 % for the focal length and the
// principal point and 0.03 for k1, through a plain lens and a strongly distorting one; a clip
// without a board is refused with the count of boards found.
#include "slam/board_calibration.h"

#include <gtest/gtest.h>

#include "rendered_clip.h"
#include "synth/scene.h"
#include "synth/trajectory.h"

namespace semap::slam {
namespace {

BoardCalibrationOptions syntheticBoard() {
  BoardCalibrationOptions o;
  o.columns = synth::kBoardColumns - 1;
  o.rows = synth::kBoardRows - 1;
  o.square_m = synth::kBoardSquareM;
  return o;
}

void expectRecovers(const PinholeCamera& truth) {
  RenderedClip clip(synth::calibrationBoard(1), "board", 120, truth);
  const BoardCalibration c = calibrateFromBoard(clip, syntheticBoard());
  std::cout << "board found in " << c.boards_found << " of " << c.frames_read << " frames, "
            << c.views_used << " views, rms " << c.rms_px << " px: fx " << c.camera.fx << " ("
            << truth.fx << "), cx " << c.camera.cx << " cy " << c.camera.cy << ", k1 "
            << c.camera.distortion[0] << " (" << truth.distortion[0] << "), k2 "
            << c.camera.distortion[1] << "\n";
  EXPECT_GE(c.views_used, 15);
  EXPECT_LT(c.rms_px, 0.5);
  EXPECT_NEAR(c.camera.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(c.camera.fy, truth.fy, 0.01 * truth.fy);
  EXPECT_NEAR(c.camera.cx, truth.cx, 0.01 * truth.width);
  EXPECT_NEAR(c.camera.cy, truth.cy, 0.01 * truth.height);
  EXPECT_NEAR(c.camera.distortion[0], truth.distortion[0], 0.03);
  EXPECT_EQ(c.camera.width, truth.width);
}

TEST(BoardCalibration, RecoversAPlainLens) {
  expectRecovers(PinholeCamera::fromFieldOfView(320, 240, 60));
}

TEST(BoardCalibration, RecoversADistortingWideLens) {
  PinholeCamera truth = PinholeCamera::fromFieldOfView(320, 240, 80);
  truth.distortion = {-0.25, 0.06, 0, 0, 0};
  expectRecovers(truth);
}

TEST(BoardCalibration, AClipWithoutABoardIsRefusedSayingSo) {
  RenderedClip clip(synth::indoorRoom(1), "handheld", 12,
                    PinholeCamera::fromFieldOfView(320, 240, 60));
  try {
    calibrateFromBoard(clip, syntheticBoard());
    FAIL() << "no board, yet calibrated";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("found in 0 of 12 frames"), std::string::npos) << e.what();
  }
  BoardCalibrationOptions square = syntheticBoard();
  square.rows = square.columns;
  EXPECT_THROW(square.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace semap::slam

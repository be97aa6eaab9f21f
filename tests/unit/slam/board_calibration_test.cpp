// `semap calibrate`'s core on rendered clips of the synthetic board, waved about as one does:
// the intrinsics it finds are the renderer's, within 1 % for the focal length and the
// principal point and 0.03 for k1, through a plain lens and a strongly distorting one, from a
// chessboard and from a ChArUco board; a clip without a board is refused with the count of
// boards found.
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

// The synthetic board as a ChArUco board: its squares, not its inner corners.
BoardCalibrationOptions syntheticCharuco() {
  BoardCalibrationOptions o;
  o.kind = BoardKind::kCharuco;
  o.columns = synth::kBoardColumns;
  o.rows = synth::kBoardRows;
  o.square_m = synth::kBoardSquareM;
  o.marker_m = synth::kCharucoMarkerM;
  return o;
}

void expectRecovers(const PinholeCamera& truth, bool charuco = false, int frames = 120) {
  RenderedClip clip(charuco ? synth::charucoBoard(1) : synth::calibrationBoard(1), "board", frames,
                    truth);
  const BoardCalibration c =
      calibrateFromBoard(clip, charuco ? syntheticCharuco() : syntheticBoard());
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

// At 640 x 480: at 320 x 240 the markers are 6 pixels wide, and through this lens the corners
// found from them put the focal length 4 % off (docs/benchmarks.md).
TEST(BoardCalibration, RecoversADistortingWideLensFromAChArUcoBoard) {
  PinholeCamera truth = PinholeCamera::fromFieldOfView(640, 480, 80);
  truth.distortion = {-0.25, 0.06, 0, 0, 0};
  expectRecovers(truth, /*charuco=*/true, 60);
}

TEST(BoardCalibration, AChArUcoBoardNeedsAKnownDictionaryAndMarkersSmallerThanItsSquares) {
  BoardCalibrationOptions o = syntheticCharuco();
  EXPECT_NO_THROW(o.validate());
  o.dictionary = "5X5_1000";
  EXPECT_NO_THROW(o.validate());
  o.dictionary = "DICT_4X4_50";
  try {
    o.validate();
    FAIL() << "an unknown dictionary passed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("known: 4X4_50"), std::string::npos) << e.what();
  }
  o = syntheticCharuco();
  o.marker_m = o.square_m;
  EXPECT_THROW(o.validate(), std::invalid_argument);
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

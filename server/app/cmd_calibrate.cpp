// `semap calibrate`: a camera's intrinsics from a clip (or image folder) of a printed
// chessboard or ChArUco board (slam/board_calibration.h), written as the calib.json every semap
// command and the upload form read. The summary on stdout gives the reprojection error and the
// views used.
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "app/command.h"
#include "core/atomic_file.h"
#include "slam/board_calibration.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

struct CalibrateArgs {
  std::string input;
  std::string board = "9x6";
  std::string charuco;  // squares; given, the board is a ChArUco board
  std::string output;
  slam::BoardCalibrationOptions options;
  bool quiet = false;
};

constexpr const char* kBoardFormat = "--board is COLUMNSxROWS of inner corners, e.g. 9x6";
constexpr const char* kCharucoFormat = "--charuco is COLUMNSxROWS of squares, e.g. 10x8";

// "9x6" -> columns 9, rows 6; `what` names the flag and its unit in the message.
void parseBoard(const std::string& text, slam::BoardCalibrationOptions& o,
                const std::string& what) {
  const size_t x = text.find('x');
  try {
    size_t used = 0;
    o.columns = std::stoi(text.substr(0, x), &used);
    if (x == std::string::npos || used != x) throw std::invalid_argument(text);
    o.rows = std::stoi(text.substr(x + 1), &used);
    if (x + 1 + used != text.size()) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    throw std::invalid_argument(what + ", not " + text);
  }
}

// A CLI check that parseBoard accepts the text.
auto acceptedBy(const std::string& what) {
  return [what](const std::string& text) {
    slam::BoardCalibrationOptions o;
    try {
      parseBoard(text, o, what);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
}

int runCalibrateCommand(CalibrateArgs args) {
  if (args.charuco.empty()) {
    parseBoard(args.board, args.options, kBoardFormat);
  } else {
    args.options.kind = slam::BoardKind::kCharuco;
    parseBoard(args.charuco, args.options, kCharucoFormat);
  }
  args.options.validate();
  const fs::path output = args.output.empty() ? fs::path("calib.json") : fs::path(args.output);
  const auto source = slam::openFrameSource(args.input);
  const slam::BoardCalibration c =
      slam::calibrateFromBoard(*source, args.options, frameProgress("semap calibrate", args.quiet));
  if (!args.quiet) std::cerr << "\n";
  nlohmann::json calib = c.camera.toJson();
  writeFileAtomically(output, calib.dump(2) + "\n");
  std::cout << nlohmann::json{{"output", output.string()},
                              {"camera", calib},
                              {"rms_px", c.rms_px},
                              {"frames", c.frames_read},
                              {"boards_found", c.boards_found},
                              {"views_used", c.views_used},
                              {"horizontal_fov_deg", c.camera.horizontalFieldOfView()}}
                   .dump(2)
            << std::endl;
  return kExitOk;
}

}  // namespace

Command addCalibrateCommand(CLI::App& root) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* app = root.add_subcommand("calibrate",
                                      "Find a camera's intrinsics from a clip of a printed "
                                      "chessboard or ChArUco board: calib.json");
  addVersionFlag(*app);
  app->add_option("input", args->input, "Video file or image folder showing the board")->required();
  CLI::Option* board = app->add_option("--board", args->board,
                                       "Chessboard: inner corners, COLUMNSxROWS (not squares)")
                           ->capture_default_str()
                           ->check(acceptedBy(kBoardFormat));
  app->add_option("--charuco", args->charuco,
                  "ChArUco board: squares, COLUMNSxROWS (OpenCV's squaresX x squaresY)")
      ->check(acceptedBy(kCharucoFormat))
      ->excludes(board);
  app->add_option("--marker", args->options.marker_m,
                  "ChArUco: side of a marker, metres (default three quarters of --square)");
  app->add_option("--dictionary", args->options.dictionary,
                  "ChArUco: OpenCV's ArUco dictionary, e.g. 4X4_50, 6X6_250, APRILTAG_36h11")
      ->capture_default_str()
      ->check([](const std::string& name) {
        try {
          slam::arucoDictionary(name);
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
        return std::string();
      });
  app->add_option("--square", args->options.square_m, "Side of a square, metres")
      ->capture_default_str();
  app->add_option("-o,--output", args->output, "calib.json to write (default ./calib.json)");
  app->add_option("--every", args->options.every, "Look for the board in every n-th frame")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_option("--max-views", args->options.max_views,
                  "Views to fit at most, the most different ones")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_flag("--k3", args->options.fit_k3, "Also fit the sixth-order radial term k3");
  app->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  return {"calibrate", app, [args] { return runCalibrateCommand(*args); }};
}

}  // namespace semap::app

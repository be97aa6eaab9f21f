// calib.json (`--calib FILE`, or found beside an upload): a camera that is accepted is
// valid, survives its own JSON, and can rectify an image of its size.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/rectifier.h"
#include "fuzz_check.h"

using namespace semap;

// Rectifying larger images only costs time per input; the maps are per pixel.
constexpr int kMaxRectifiedPixels = 64 * 64;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json json = nlohmann::json::parse(fuzz::text(data, size), nullptr, false);
  if (json.is_discarded()) return 0;
  PinholeCamera camera;
  try {
    camera = PinholeCamera::fromJson(json);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  camera.validate();  // throws (uncaught: a finding) if fromJson let a bad camera through
  const PinholeCamera again = PinholeCamera::fromJson(camera.toJson());
  fuzz::check(again.width == camera.width && again.height == camera.height &&
                  again.fx == camera.fx && again.fy == camera.fy && again.cx == camera.cx &&
                  again.cy == camera.cy && again.distortion == camera.distortion,
              "camera JSON round trip changed the camera");

  if (int64_t{camera.width} * camera.height > kMaxRectifiedPixels) return 0;
  try {
    const Rectifier rectifier(camera);
    cv::Mat image(camera.height, camera.width, CV_8UC3, cv::Scalar(40, 120, 200));
    cv::Mat colour, grey;
    rectifier.rectify(image, colour, grey);
    fuzz::check(colour.cols == rectifier.outputCamera().width &&
                    colour.rows == rectifier.outputCamera().height,
                "rectified image has the wrong size");
    fuzz::check(cv::checkRange(grey, true, nullptr, 0, 256), "rectified grey values out of range");
  } catch (const std::invalid_argument&) {  // smaller than the pyramid needs
  }
  return 0;
}

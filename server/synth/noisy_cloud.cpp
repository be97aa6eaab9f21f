#include "synth/noisy_cloud.h"

#include <algorithm>
#include <cmath>

#include "synth/renderer.h"
#include "synth/simulated_cnn.h"
#include "synth/trajectory.h"

namespace semap::synth {

NoisyCloud noisyRoomCloud(size_t points, double accuracy, uint32_t seed) {
  const Scene scene = indoorRoom(seed);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  const size_t per_view = static_cast<size_t>(camera.width) * camera.height;
  // Five views at least, sampled with a pixel stride so that the points spread over all of
  // them, as a map's keyframes do; more views for more points than five full frames.
  const int views = static_cast<int>(std::max<size_t>(5, (points + per_view - 1) / per_view));
  const int stride = std::max(
      1, static_cast<int>(std::sqrt(double(views) * per_view / std::max<size_t>(points, 1))));
  // Views 2 s apart: they overlap, as keyframes of a sweep do.
  const auto poses = makeTrajectory(scene, "handheld", 60 * views, seed);
  std::vector<RenderedFrame> frames;
  std::vector<cv::Mat> labels;
  for (int v = 0; v < views; ++v) {
    frames.push_back(render(scene, camera, poses[60 * v], {.supersampling = 1}));
    labels.push_back(frames.back().label);
  }
  SimulatedCnnOptions cnn_options;
  cnn_options.accuracy = accuracy;
  cnn_options.seed = seed;
  const SimulatedCnn cnn(scene.classes, cnn_options, labels);
  NoisyCloud cloud;
  cloud.classes = scene.classes;
  std::vector<float> depths;
  for (int v = 0; v < views; ++v) {
    const ScoreMap scores = cnn.predict(frames[v].label, v);
    for (int y = 0; y < camera.height; y += stride)
      for (int x = 0; x < camera.width; x += stride) {
        if (cloud.truth.size() >= points) break;
        const float z = frames[v].depth.at<float>(y, x);
        cloud.position.push_back((poses[60 * v] * camera.unproject(x, y, z)).cast<float>());
        const cv::Vec3f n = frames[v].normal.at<cv::Vec3f>(y, x);
        cloud.normal.emplace_back(n[0], n[1], n[2]);
        const uint8_t* s = scores.pixel(x, y);
        float sum = 0;
        for (int c = 0; c < scores.classes; ++c) sum += s[c];
        for (int c = 0; c < scores.classes; ++c) cloud.probability.push_back(s[c] / sum);
        cloud.truth.push_back(frames[v].label.at<uint8_t>(y, x));
        depths.push_back(z);
      }
  }
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  cloud.median_depth = depths[depths.size() / 2];
  return cloud;
}

}  // namespace semap::synth

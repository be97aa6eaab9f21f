#include "gpu/crf/device_cloud.h"

#include <algorithm>
#include <cmath>

#include "core/parallel.h"

namespace semap::gpu::crf {

DeviceCloud DeviceCloud::upload(Context& context, const CrfInput& in) {
  DeviceCloud cloud;
  const size_t n = in.size(), m = static_cast<size_t>(in.classes);
  cloud.points = static_cast<uint32_t>(n);
  cloud.classes = static_cast<uint32_t>(m);
  const size_t stride = cloud.stride();
  std::vector<float> position(4 * std::max<size_t>(n, 1), 0.0f), normal(position.size(), 0.0f);
  std::vector<float> probability(stride * std::max<size_t>(n, 1), 0.0f),
      log_p(probability.size(), -1e30f);
  parallelFor(n, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      for (int a = 0; a < 3; ++a) {
        position[4 * i + a] = in.position[i][a];
        normal[4 * i + a] = in.normal[i][a];
      }
      for (size_t c = 0; c < m; ++c) {
        const float p = in.probability[i * m + c];
        probability[i * stride + c] = p;
        log_p[i * stride + c] = std::log(std::max(p, 1e-30f));
      }
    }
  });
  cloud.position = uploadBuffer(context, position, "crf.position");
  cloud.normal = uploadBuffer(context, normal, "crf.normal");
  cloud.probability = uploadBuffer(context, probability, "crf.probability");
  cloud.log_p = uploadBuffer(context, log_p, "crf.log_p");
  return cloud;
}

}  // namespace semap::gpu::crf

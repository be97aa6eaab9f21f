#include "slam/keyframe_graph_stage.h"

#include <chrono>

#include "core/latency.h"

namespace semap::slam {

KeyframeGraphStage::KeyframeGraphStage(const StageContext& context,
                                       BoundedQueue<GraphMessage>& input)
    : context_(context), input_(input), optimiser_(context.options.optimiser) {}

void KeyframeGraphStage::start(std::function<void(std::exception_ptr)> fail) {
  thread_.start(
      "slam-graph", [this] { run(); }, std::move(fail));
}

void KeyframeGraphStage::run() {
  while (auto message = input_.pop()) {
    const auto start = std::chrono::steady_clock::now();
    if (std::holds_alternative<GraphReset>(*message)) {
      optimiser_.reset();
      continue;
    }
    const std::vector<KeyframePose> changed =
        optimiser_.addKeyframe(std::get<KeyframePtr>(*message));
    if (context_.listener && changed.size() > 1) context_.listener->posesUpdated(changed);
    const double ms = millisecondsSince(start);
    context_.counters.update([&](SlamStats& s) {
      s.graph.total_ms += ms;
      ++s.graph.count;
    });
  }
}

}  // namespace semap::slam

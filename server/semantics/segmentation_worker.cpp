#include "semantics/segmentation_worker.h"

#include "core/log.h"

namespace semap::semantics {

SegmentationWorker::SegmentationWorker(std::unique_ptr<Segmenter> segmenter, Callback on_result,
                                       size_t queue_capacity)
    : segmenter_(std::move(segmenter)), on_result_(std::move(on_result)), queue_(queue_capacity) {
  thread_ = std::thread([this] { run(); });
}

SegmentationWorker::~SegmentationWorker() { finish(); }

bool SegmentationWorker::submit(SegmentRequest request) { return queue_.push(std::move(request)); }

void SegmentationWorker::finish() {
  queue_.close();
  if (thread_.joinable()) thread_.join();
}

SegmentationWorker::Stats SegmentationWorker::stats() const {
  return {segmented_.load(), failed_.load(), total_ms_.load()};
}

void SegmentationWorker::run() {
  while (std::optional<SegmentRequest> request = queue_.pop()) {
    Result result;
    result.frame_index = request->frame_index;
    result.name = request->name;
    try {
      result.segmentation = segmenter_->segment(*request);
      ++segmented_;
      total_ms_.store(total_ms_.load() + result.segmentation->milliseconds);
    } catch (const std::exception& e) {
      result.error = e.what();
      ++failed_;
      log::warn("segment", "frame " + request->name + " skipped: " + e.what());
    }
    if (on_result_) on_result_(std::move(result));
  }
}

}  // namespace semap::semantics

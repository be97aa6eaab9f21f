// Runs a Segmenter on its own thread (the paper's segmentation process): keyframes go in
// through a bounded queue, results come out through a callback on the worker thread. A frame
// whose segmentation fails is logged, counted and reported with its error; it never stops
// the worker.
//
//   SegmentationWorker worker(std::move(segmenter), [&](SegmentationWorker::Result r) {...});
//   worker.submit({image, index, name});   // blocks while the queue is full
//   worker.finish();                       // waits for everything submitted
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "core/bounded_queue.h"
#include "semantics/segmenter.h"

namespace semap::semantics {

class SegmentationWorker {
 public:
  struct Result {
    int64_t frame_index = -1;
    std::string name;
    std::optional<Segmentation> segmentation;  // empty when it failed
    std::string error;                         // why it failed
  };
  struct Stats {
    uint64_t segmented = 0;
    uint64_t failed = 0;
    double total_ms = 0;  // segmenter time of the successful frames
  };
  using Callback = std::function<void(Result)>;

  // `queue_capacity`: keyframes waiting at most; 4 keeps memory small and the CNN busy.
  SegmentationWorker(std::unique_ptr<Segmenter> segmenter, Callback on_result,
                     size_t queue_capacity = 4);
  ~SegmentationWorker();  // finish()
  SegmentationWorker(const SegmentationWorker&) = delete;
  SegmentationWorker& operator=(const SegmentationWorker&) = delete;

  // Blocks while the queue is full; false once finish() was called.
  bool submit(SegmentRequest request);
  // Closes the queue and waits until every submitted frame has been handled. Idempotent.
  void finish();

  Stats stats() const;
  const ClassSet& classes() const { return segmenter_->classes(); }

 private:
  void run();

  std::unique_ptr<Segmenter> segmenter_;  // used by the worker thread only
  Callback on_result_;
  BoundedQueue<SegmentRequest> queue_;
  std::atomic<uint64_t> segmented_{0}, failed_{0};
  std::atomic<double> total_ms_{0};
  std::thread thread_;
};

}  // namespace semap::semantics

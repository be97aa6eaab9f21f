// Depth map versions published by the depth-mapping stage for the tracking stage, each
// readable once it exists (version = the mapping step after which it holds). Thread-safe.
#pragma once

#include <condition_variable>
#include <iterator>
#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>

#include "slam/tracking_reference.h"

namespace semap::slam {

class ReferenceBoard {
 public:
  void publish(int version, ReferencePtr reference) {
    std::lock_guard lock(mutex_);
    references_[version] = std::move(reference);
    changed_.notify_all();
  }
  // Blocks until `version` exists; older versions are forgotten.
  ReferencePtr waitFor(int version) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return failed_ || references_.count(version) > 0; });
    if (failed_) throw std::runtime_error("slam: the mapping thread stopped");
    references_.erase(references_.begin(), references_.lower_bound(version));
    return references_.at(version);
  }
  // Blocks until `version` or a later one exists; returns the newest and its version, and
  // forgets the older ones (a live tracker takes what mapping has, however far behind).
  std::pair<int, ReferencePtr> waitForNewest(int version) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] {
      return failed_ || (!references_.empty() && references_.rbegin()->first >= version);
    });
    if (failed_) throw std::runtime_error("slam: the mapping thread stopped");
    references_.erase(references_.begin(), std::prev(references_.end()));
    return *references_.rbegin();
  }
  // Wakes every waiter with an error: a stage failed.
  void fail() {
    std::lock_guard lock(mutex_);
    failed_ = true;
    changed_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<int, ReferencePtr> references_;
  bool failed_ = false;
};

}  // namespace semap::slam

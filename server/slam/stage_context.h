// What the three SLAM stages (tracking, depth mapping, keyframe graph) share: the camera and
// options, the listener, the counters, and the archive of finalised keyframes; and the thread
// each stage runs on. Everything here is thread-safe.
#pragma once

#include <pthread.h>

#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "slam/keyframe.h"
#include "slam/slam_options.h"
#include "slam/slam_system.h"

namespace semap::slam {

// Finalised keyframes with the mapping step that finalised them: the depth-mapping stage adds
// them, the tracking stage relocalises against those of steps it has seen (so that a file
// source stays deterministic), and the system lists them at the end.
class KeyframeArchive {
 public:
  void add(int seq, KeyframePtr keyframe) {
    std::lock_guard lock(mutex_);
    entries_.emplace_back(seq, std::move(keyframe));
  }
  // Oldest first; `up_to_seq`: only those finalised by that step.
  std::vector<KeyframePtr> finalisedBy(int up_to_seq) const {
    std::lock_guard lock(mutex_);
    std::vector<KeyframePtr> out;
    for (const auto& [seq, keyframe] : entries_)
      if (seq <= up_to_seq) out.push_back(keyframe);
    return out;
  }
  std::vector<KeyframePtr> all() const { return finalisedBy(std::numeric_limits<int>::max()); }
  // The one with `id`, or null.
  KeyframePtr find(int id) const {
    std::lock_guard lock(mutex_);
    for (const auto& [seq, keyframe] : entries_)
      if (keyframe->id == id) return keyframe;
    return nullptr;
  }
  void clear() {
    std::lock_guard lock(mutex_);
    entries_.clear();
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::pair<int, KeyframePtr>> entries_;
};

// SlamStats, updated by every stage.
class SlamCounters {
 public:
  template <typename F>
  void update(F&& change) {
    std::lock_guard lock(mutex_);
    change(stats_);
  }
  SlamStats get() const {
    std::lock_guard lock(mutex_);
    return stats_;
  }

 private:
  mutable std::mutex mutex_;
  SlamStats stats_;
};

struct StageContext {
  const PinholeCamera& camera;
  const SlamOptions& options;
  SlamListener* listener;  // may be null
  SlamCounters& counters;
  KeyframeArchive& archive;
};

// A stage's thread: runs `body` and hands an exception it throws to `fail`. `name` (at most
// 15 characters) is what top -H, perf and gdb show for it.
class StageThread {
 public:
  StageThread() = default;
  StageThread(const StageThread&) = delete;
  StageThread& operator=(const StageThread&) = delete;
  ~StageThread() { join(); }

  void start(const char* name, std::function<void()> body,
             std::function<void(std::exception_ptr)> fail) {
    thread_ = std::thread([name, body = std::move(body), fail = std::move(fail)] {
      pthread_setname_np(pthread_self(), name);
      try {
        body();
      } catch (...) {
        fail(std::current_exception());
      }
    });
  }
  void join() {
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::thread thread_;
};

}  // namespace semap::slam

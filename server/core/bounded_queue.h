// A bounded blocking queue joining pipeline stages (docs/architecture.md §3): push blocks while the
// queue is full (backpressure, so a file source loses nothing), tryPush refuses instead,
// pushEvictingOldest makes room by dropping the oldest item (a live source, whose newest
// frame matters most), pop blocks until an item arrives or the queue is closed and drained.
// Thread-safe; any number of producers and consumers.
//
//   BoundedQueue<Keyframe> queue(8);
//   producer:  queue.push(std::move(kf));  ...  queue.close();
//   consumer:  while (auto kf = queue.pop()) handle(*kf);
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>

namespace semap {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(size_t capacity) : capacity_(capacity) {
    if (capacity == 0) throw std::invalid_argument("BoundedQueue: capacity must be positive");
  }

  // Blocks while full. Returns false (and drops `item`) if the queue is closed.
  bool push(T item) {
    std::unique_lock lock(mutex_);
    not_full_.wait(lock, [&] { return closed_ || items_.size() < capacity_; });
    if (closed_) return false;
    items_.push_back(std::move(item));
    not_empty_.notify_one();
    return true;
  }

  // Never blocks: false if full or closed.
  bool tryPush(T item) {
    std::lock_guard lock(mutex_);
    if (closed_ || items_.size() >= capacity_) return false;
    items_.push_back(std::move(item));
    not_empty_.notify_one();
    return true;
  }

  // Never blocks: when full, the oldest item goes to make room. Returns how many items were
  // dropped (0 or 1), or -1 (and drops `item`) if the queue is closed.
  int pushEvictingOldest(T item) {
    std::lock_guard lock(mutex_);
    if (closed_) return -1;
    int evicted = 0;
    if (items_.size() >= capacity_) {
      items_.pop_front();
      evicted = 1;
    }
    items_.push_back(std::move(item));
    not_empty_.notify_one();
    return evicted;
  }

  // Blocks until an item is available; nullopt once the queue is closed and empty.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
  // GCC 12 at -O3 calls a moved std::variant of shared_ptrs in an optional "uninitialized" (a
  // false positive, GCC bug 80635): the item is always a constructed one.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
  std::optional<T> pop() {
    std::unique_lock lock(mutex_);
    not_empty_.wait(lock, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    not_full_.notify_one();
    return item;
  }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

  // Wakes everyone; pushes fail from now on, pops drain what is left.
  void close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    not_empty_.notify_all();
    not_full_.notify_all();
  }

  size_t size() const {
    std::lock_guard lock(mutex_);
    return items_.size();
  }
  size_t capacity() const { return capacity_; }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> items_;  // guarded by mutex_
  bool closed_ = false;  // guarded by mutex_
};

}  // namespace semap

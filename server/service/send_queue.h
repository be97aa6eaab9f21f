// A subscriber's outgoing messages (docs/architecture.md §9): bounded in bytes, and a message that
// supersedes an earlier one still waiting (the same coalescing key: the latest status, a
// chunk's latest labels, the current poses) replaces it — the old one is dropped and the new
// one goes to the back, so it never overtakes what it depends on. Not thread-safe: owned by
// one connection's strand.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>

namespace semap::service {

using Bytes = std::shared_ptr<const std::string>;

class SendQueue {
 public:
  explicit SendQueue(size_t max_bytes) : max_bytes_(max_bytes) {}

  // False when the queue would exceed its bound even after coalescing: the subscriber is too
  // slow and must be dropped. An empty key is never coalesced.
  bool push(Bytes message, const std::string& key);
  Bytes pop();  // nullptr when empty
  bool empty() const { return items_.empty(); }
  size_t bytes() const { return bytes_; }
  uint64_t coalesced() const { return coalesced_; }

 private:
  struct Item {
    Bytes message;
    std::string key;
  };
  size_t max_bytes_;
  size_t bytes_ = 0;
  uint64_t coalesced_ = 0;
  std::deque<Item> items_;
};

}  // namespace semap::service

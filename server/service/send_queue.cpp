#include "service/send_queue.h"

#include <algorithm>

namespace semap::service {

bool SendQueue::push(Bytes message, const std::string& key) {
  if (!key.empty()) {
    const auto it =
        std::find_if(items_.begin(), items_.end(), [&](const Item& i) { return i.key == key; });
    if (it != items_.end()) {
      bytes_ -= it->message->size();
      items_.erase(it);
      ++coalesced_;
    }
  }
  if (bytes_ + message->size() > max_bytes_ && !items_.empty()) return false;
  bytes_ += message->size();
  items_.push_back({std::move(message), key});
  return true;
}

Bytes SendQueue::pop() {
  if (items_.empty()) return nullptr;
  Bytes out = std::move(items_.front().message);
  items_.pop_front();
  bytes_ -= out->size();
  return out;
}

}  // namespace semap::service

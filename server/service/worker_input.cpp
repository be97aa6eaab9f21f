#include "service/worker_input.h"

#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <stdexcept>

#include "stream/frame_channel.h"

namespace semap::service {

WorkerInput::WorkerInput(int socket, size_t max_frames)
    : fd_(::dup(socket)), max_frames_(std::max<size_t>(max_frames, 1)) {
  if (fd_ < 0) throw std::runtime_error("worker input: dup failed");
  writer_ = std::thread([this] { writeLoop(); });
}

WorkerInput::~WorkerInput() {
  std::unique_lock lock(mutex_);
  ended_ = true;
  wake_.notify_one();
  // A worker that has stopped reading must not hold the server: after a moment, what is
  // still being written is cut off.
  if (!finished_cv_.wait_for(lock, std::chrono::seconds(2), [&] { return finished_; }))
    ::shutdown(fd_, SHUT_RDWR);
  lock.unlock();
  writer_.join();
  ::close(fd_);
}

bool WorkerInput::send(const proto::ClientMessage& message) {
  const bool is_frame = message.has_live_frame();
  std::string bytes = stream::frame(message.SerializeAsString());
  std::lock_guard lock(mutex_);
  if (ended_ || broken_) return false;
  const auto isFrame = [](const auto& entry) { return entry.second; };
  if (is_frame && static_cast<size_t>(std::count_if(waiting_.begin(), waiting_.end(), isFrame)) >=
                      max_frames_) {
    waiting_.erase(std::find_if(waiting_.begin(), waiting_.end(), isFrame));
    ++dropped_;
  }
  waiting_.emplace_back(std::move(bytes), is_frame);
  wake_.notify_one();
  return true;
}

void WorkerInput::end() {
  std::lock_guard lock(mutex_);
  ended_ = true;
  wake_.notify_one();
}

uint64_t WorkerInput::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

void WorkerInput::writeLoop() {
  while (true) {
    std::string bytes;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return ended_ || broken_ || !waiting_.empty(); });
      if (broken_ || waiting_.empty()) break;  // ended and everything sent
      bytes = std::move(waiting_.front().first);
      waiting_.pop_front();
    }
    for (size_t done = 0; done < bytes.size();) {
      // MSG_NOSIGNAL: a worker that has gone is a failed write, not a SIGPIPE.
      const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        std::lock_guard lock(mutex_);
        broken_ = true;
        waiting_.clear();
        break;
      }
      done += static_cast<size_t>(n);
    }
  }
  ::shutdown(fd_, SHUT_WR);
  std::lock_guard lock(mutex_);
  finished_ = true;
  finished_cv_.notify_all();
}

}  // namespace semap::service

// What the server sends a live session's worker (docs/architecture.md §3): the client's frames,
// framed as on the worker's socket (stream/frame_channel.h), written by a thread of its own so
// that the connection that receives them never blocks. At most `max_frames` frames wait; a
// newer one pushes out the oldest (counted), as the worker itself does when SLAM is behind.
// end() sends what waits, then shuts the socket's sending side: the worker sees the input end.
// Thread-safe.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>

#include "semap.pb.h"

namespace semap::service {

class WorkerInput {
 public:
  // Writes to a duplicate of `socket` (owned from here on).
  explicit WorkerInput(int socket, size_t max_frames = 4);
  ~WorkerInput();  // end(), then waits for the thread
  WorkerInput(const WorkerInput&) = delete;
  WorkerInput& operator=(const WorkerInput&) = delete;

  // Queues a message; a LiveFrame may be pushed out by later ones. False once ended or the
  // worker has gone.
  bool send(const proto::ClientMessage& message);
  void end();
  uint64_t dropped() const;

 private:
  void writeLoop();

  int fd_;
  size_t max_frames_;
  mutable std::mutex mutex_;
  std::condition_variable wake_, finished_cv_;
  std::deque<std::pair<std::string, bool>> waiting_;  // framed bytes, is a frame
  uint64_t dropped_ = 0;
  bool ended_ = false, broken_ = false, finished_ = false;
  std::thread writer_;
};

}  // namespace semap::service

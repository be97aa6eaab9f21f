// A session's worker process (docs/architecture.md §3): `semap worker` started with a socket on fd
// 3, in its own process group, with its output in a log file and optional limits on memory and
// time. A thread reads its framed messages (stream/frame_channel.h) and reports its end: the exit
// status, or the signal that killed it. The worker dies with the server (it gets SIGKILL when the
// thread that started it ends).
#pragma once

#include <sys/types.h>

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "semap.pb.h"
#include "service/worker_input.h"

namespace semap::service {

struct WorkerLimits {
  uint64_t memory_bytes = 0;  // address space (RLIMIT_AS); 0 = none
  double max_seconds = 0;     // wall time before SIGKILL; 0 = none

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("memory_bytes", self.memory_bytes);
    visit("max_seconds", self.max_seconds);
  }
};

struct WorkerExit {
  int exit_code = -1;  // when it exited by itself
  int signal = 0;      // when a signal ended it
  bool timed_out = false;
  std::string describe() const;  // "exited with status 1", "killed by signal 9 (Killed)"
};

class WorkerProcess {
 public:
  using MessageFn = std::function<void(const proto::ServerMessage&)>;
  using ExitFn = std::function<void(const WorkerExit&)>;

  // `arguments` follow the executable; " --fd 3" is added. Throws std::runtime_error when the
  // process cannot be started.
  WorkerProcess(const std::filesystem::path& executable, std::vector<std::string> arguments,
                const std::filesystem::path& log_file, WorkerLimits limits, MessageFn on_message,
                ExitFn on_exit);
  // Kills the worker if it still runs and waits for the reading thread (unless called from it).
  ~WorkerProcess();
  WorkerProcess(const WorkerProcess&) = delete;
  WorkerProcess& operator=(const WorkerProcess&) = delete;

  // The way to send the worker messages (a live session's frames); made on first use.
  std::shared_ptr<WorkerInput> input();
  // Frames the input pushed out before the worker read them (0 without an input).
  uint64_t inputDropped() const;
  void terminate();  // SIGTERM: the worker keeps what it mapped and exits
  void kill();       // SIGKILL
  pid_t pid() const { return pid_.load(); }

 private:
  void run();  // the reading thread, until the worker has exited

  WorkerLimits limits_;
  MessageFn on_message_;
  ExitFn on_exit_;
  std::atomic<pid_t> pid_{0};
  std::atomic<bool> kill_requested_{false};
  int socket_ = -1;
  mutable std::mutex input_mutex_;
  std::shared_ptr<WorkerInput> input_;
  std::thread thread_;
};

// Runs `executable arguments...` to the end and returns its standard output; for short
// helpers such as the upload probe. Throws std::runtime_error with the reason (its standard
// error, exit status or signal) when it fails or runs past `timeout_s`.
std::string runHelper(const std::filesystem::path& executable,
                      const std::vector<std::string>& arguments, double timeout_s);

}  // namespace semap::service

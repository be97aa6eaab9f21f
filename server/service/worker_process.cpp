#include "service/worker_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <future>
#include <stdexcept>

#include "core/log.h"
#include "stream/frame_channel.h"

namespace semap::service {
namespace {

// The worker's end of the socket, by convention.
constexpr int kWorkerFd = 3;

std::vector<char*> argv(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

// In the child between fork and exec: only async-signal-safe calls.
[[noreturn]] void execChild(char* const* args, int socket_fd, int log_fd,
                            [[maybe_unused]] const WorkerLimits& limits) {
  ::setpgid(0, 0);  // the terminal's Ctrl-C is for the server, which stops its workers itself
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  const int null_fd = ::open("/dev/null", O_RDONLY);
  if (null_fd >= 0) ::dup2(null_fd, 0);
  if (log_fd >= 0) ::dup2(log_fd, 1), ::dup2(log_fd, 2);
  if (socket_fd >= 0) ::dup2(socket_fd, kWorkerFd);
  ::close_range(kWorkerFd + 1, ~0u, 0);
  // AddressSanitizer reserves terabytes of address space for its shadow memory: a sanitizer
  // build cannot have an address-space limit.
#ifndef SEMAP_SANITIZED
  if (limits.memory_bytes > 0) {
    const rlimit limit{limits.memory_bytes, limits.memory_bytes};
    ::setrlimit(RLIMIT_AS, &limit);
  }
#endif
  ::execv(args[0], args);
  static constexpr char kMessage[] = "semap: cannot start the worker executable\n";
  [[maybe_unused]] const ssize_t n = ::write(2, kMessage, sizeof(kMessage) - 1);
  ::_exit(127);
}

WorkerExit exitOf(int status) {
  WorkerExit e;
  if (WIFEXITED(status)) e.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) e.signal = WTERMSIG(status);
  return e;
}

}  // namespace

std::string WorkerExit::describe() const {
  if (timed_out)
    return "stopped at the time limit (killed by signal " + std::to_string(signal) + ")";
  if (signal != 0)
    return "killed by signal " + std::to_string(signal) + " (" + ::strsignal(signal) + ")";
  return "exited with status " + std::to_string(exit_code);
}

WorkerProcess::WorkerProcess(const std::filesystem::path& executable,
                             std::vector<std::string> arguments,
                             const std::filesystem::path& log_file, WorkerLimits limits,
                             MessageFn on_message, ExitFn on_exit)
    : limits_(limits), on_message_(std::move(on_message)), on_exit_(std::move(on_exit)) {
  // The process is forked by the reading thread, so that it lives exactly as long as the
  // thread (PR_SET_PDEATHSIG follows the thread that forked). Wait until it has started.
  std::promise<void> started;
  std::future<void> ready = started.get_future();
  thread_ = std::thread([this, executable, arguments = std::move(arguments), log_file,
                         started = std::move(started)]() mutable {
    try {
      int fds[2];
      if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0)
        throw std::runtime_error(std::string("socketpair: ") + std::strerror(errno));
      socket_ = fds[0];
      const int log_fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
      std::vector<std::string> strings{executable.string()};
      strings.insert(strings.end(), arguments.begin(), arguments.end());
      strings.push_back("--fd");
      strings.push_back(std::to_string(kWorkerFd));
      std::vector<char*> args = argv(strings);
      const pid_t pid = ::fork();
      if (pid == 0) execChild(args.data(), fds[1], log_fd, limits_);
      const int fork_errno = errno;
      ::close(fds[1]);
      if (log_fd >= 0) ::close(log_fd);
      if (pid < 0) {
        ::close(socket_);
        throw std::runtime_error(std::string("fork: ") + std::strerror(fork_errno));
      }
      pid_ = pid;
      started.set_value();
    } catch (...) {
      started.set_exception(std::current_exception());
      return;
    }
    run();
  });
  try {
    ready.get();
  } catch (...) {
    thread_.join();
    throw;
  }
}

void WorkerProcess::run() {
  const auto start = std::chrono::steady_clock::now();
  stream::FrameReader reader;
  std::array<char, 1 << 16> buffer{};
  bool timed_out = false;
  std::string failure;
  while (true) {
    pollfd p{socket_, POLLIN, 0};
    // Wakes up now and then to check the time limit and a kill request.
    const int ready = ::poll(&p, 1, 200);
    if (kill_requested_) ::kill(pid_, SIGKILL);
    if (limits_.max_seconds > 0 && !timed_out &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
            limits_.max_seconds) {
      timed_out = true;
      ::kill(pid_, SIGKILL);
    }
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;
    const ssize_t n = ::read(socket_, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    try {
      reader.feed({buffer.data(), static_cast<size_t>(n)});
      while (std::optional<std::string> payload = reader.next()) {
        proto::ServerMessage message;
        if (!message.ParseFromString(*payload))
          throw std::runtime_error("a message that does not parse");
        on_message_(message);
      }
    } catch (const std::exception& e) {
      // A worker that breaks the protocol is stopped: nothing it says can be trusted.
      log::error("worker", "pid " + std::to_string(pid_) + ": " + e.what() + "; killing it");
      ::kill(pid_, SIGKILL);
      break;
    }
  }
  {
    std::lock_guard lock(input_mutex_);  // input() must not duplicate a closed descriptor
    ::close(socket_);
    socket_ = -1;
  }
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  WorkerExit exit = exitOf(status);
  exit.timed_out = timed_out;
  on_exit_(exit);
}

WorkerProcess::~WorkerProcess() {
  if (!thread_.joinable()) return;
  if (std::this_thread::get_id() == thread_.get_id()) {
    thread_.detach();  // destroyed from its own exit callback: the thread ends right after
    return;
  }
  kill();
  thread_.join();
}

std::shared_ptr<WorkerInput> WorkerProcess::input() {
  std::lock_guard lock(input_mutex_);
  if (!input_) {
    if (socket_ < 0) throw std::runtime_error("the worker has already exited");
    input_ = std::make_shared<WorkerInput>(socket_);
  }
  return input_;
}

uint64_t WorkerProcess::inputDropped() const {
  std::lock_guard lock(input_mutex_);
  return input_ ? input_->dropped() : 0;
}

void WorkerProcess::terminate() {
  if (pid_ > 0) ::kill(pid_, SIGTERM);
}

void WorkerProcess::kill() { kill_requested_ = true; }

std::string runHelper(const std::filesystem::path& executable,
                      const std::vector<std::string>& arguments, double timeout_s) {
  int out[2], err[2];
  if (::pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  if (::pipe2(err, O_CLOEXEC) != 0) {
    ::close(out[0]), ::close(out[1]);
    throw std::runtime_error("pipe failed");
  }
  std::vector<std::string> strings{executable.string()};
  strings.insert(strings.end(), arguments.begin(), arguments.end());
  std::vector<char*> args = argv(strings);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::dup2(err[1], 2);
    ::close_range(3, ~0u, 0);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ::close(out[1]), ::close(err[1]);
  if (pid < 0) {
    ::close(out[0]), ::close(err[0]);
    throw std::runtime_error("fork failed");
  }
  std::string output, error;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  bool timed_out = false;
  std::array<pollfd, 2> fds{pollfd{out[0], POLLIN, 0}, pollfd{err[0], POLLIN, 0}};
  int open_fds = 2;
  std::array<char, 4096> buffer{};
  while (open_fds > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      ::kill(pid, SIGKILL);
      break;
    }
    if (::poll(fds.data(), fds.size(), static_cast<int>(left.count())) < 0 && errno != EINTR) break;
    for (pollfd& p : fds) {
      if (p.fd < 0 || p.revents == 0) continue;
      const ssize_t n = ::read(p.fd, buffer.data(), buffer.size());
      if (n <= 0) {
        ::close(p.fd);
        p.fd = -1;
        --open_fds;
        continue;
      }
      (p.fd == out[0] ? output : error).append(buffer.data(), static_cast<size_t>(n));
    }
  }
  for (pollfd& p : fds)
    if (p.fd >= 0) ::close(p.fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) throw std::runtime_error("took longer than " + std::to_string(timeout_s) + " s");
  const WorkerExit exit = exitOf(status);
  if (exit.signal != 0 || exit.exit_code != 0) {
    while (!error.empty() && (error.back() == '\n' || error.back() == ' ')) error.pop_back();
    throw std::runtime_error(error.empty() ? exit.describe() : error);
  }
  return output;
}

}  // namespace semap::service

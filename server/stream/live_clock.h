// Latency from capture on a live client (docs/architecture.md §3): a frame carries its capture
// time on the client's clock, which need not agree with the worker's. The clock offset is
// estimated as the smallest arrival-minus-capture difference seen, so the fastest frame's
// transit counts as zero: the estimate is low by that transit (milliseconds on a local network)
// and holds however far apart the clocks are. Thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <limits>

namespace semap::stream {

class LiveClock {
 public:
  // Seconds since the Unix epoch on this machine.
  static double now() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  }

  // A frame captured at `capture_s` (client clock) arrived at `arrival_s` (this clock).
  void arrived(double capture_s, double arrival_s) {
    const double offset = arrival_s - capture_s;
    double best = offset_.load();
    while (offset < best && !offset_.compare_exchange_weak(best, offset)) {
    }
  }

  // Milliseconds from the capture at `capture_s` (client clock) to `at_s` (this clock); 0
  // before any frame has arrived.
  double millisecondsSince(double capture_s, double at_s = now()) const {
    const double offset = offset_.load();
    if (offset == std::numeric_limits<double>::infinity()) return 0;
    return (at_s - capture_s - offset) * 1000.0;
  }

 private:
  std::atomic<double> offset_{std::numeric_limits<double>::infinity()};
};

}  // namespace semap::stream

// parallelFor: splits [0, n) into contiguous blocks run on up to `threads` std::threads
// (0 = one per hardware thread). Blocks are fixed by n and the thread count alone, so work
// that writes only its own indices gives the same result however it is scheduled.
// Exceptions thrown by `body` are rethrown (the first one) after all threads finish.
#pragma once

#include <algorithm>
#include <cstddef>
#include <functional>
#include <thread>
#include <vector>

namespace semap {

void parallelFor(size_t n, const std::function<void(size_t begin, size_t end)>& body,
                 unsigned threads = 0);

// std::sort of `v` on up to `threads` threads (0 = one per hardware thread): parts sorted at
// once, then merged. Where no two elements are equivalent the result is std::sort's.
template <typename T>
void parallelSort(std::vector<T>& v, unsigned threads = 0) {
  constexpr size_t kMinPart = size_t{1} << 15;  // below this, threads cost more than they save
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  const size_t parts = std::min<size_t>(threads, v.size() / kMinPart);
  if (parts < 2) {
    std::sort(v.begin(), v.end());
    return;
  }
  auto bound = [&](size_t k) {
    return v.begin() + static_cast<std::ptrdiff_t>(v.size() * k / parts);
  };
  parallelFor(
      parts,
      [&](size_t first, size_t last) {
        for (size_t k = first; k < last; ++k) std::sort(bound(k), bound(k + 1));
      },
      static_cast<unsigned>(parts));
  for (size_t width = 1; width < parts; width *= 2)
    for (size_t k = 0; k + width < parts; k += 2 * width)
      std::inplace_merge(bound(k), bound(k + width), bound(std::min(parts, k + 2 * width)));
}

}  // namespace semap

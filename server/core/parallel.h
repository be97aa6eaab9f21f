// parallelFor: splits [0, n) into contiguous blocks run on up to `threads` std::threads
// (0 = one per hardware thread). Blocks are fixed by n and the thread count alone, so work
// that writes only its own indices gives the same result however it is scheduled.
// Exceptions thrown by `body` are rethrown (the first one) after all threads finish.
#pragma once

#include <cstddef>
#include <functional>

namespace semap {

void parallelFor(size_t n, const std::function<void(size_t begin, size_t end)>& body,
                 unsigned threads = 0);

}  // namespace semap

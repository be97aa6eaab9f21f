// Big arrays and page faults: an array of tens of megabytes is otherwise backed one 4 KiB page
// fault at a time when it is first written, and in a virtual machine that first touch costs
// more than the work on the array (512 MB: 1.2-1.5 s in 4 KiB pages, 0.1-0.8 s in 2 MiB ones
// on the development VM). Advising huge pages before the first write cuts the faults 512-fold
// where the kernel has transparent huge pages in `madvise` mode (Debian's default).
#pragma once

#include <cstddef>
#include <vector>

namespace semap {

// Asks the kernel to back the whole 2 MiB pages within [data, data + bytes) with huge pages.
void preferHugePages(void* data, size_t bytes);

// `v` with capacity for `n` elements, advised as huge pages before anything writes them.
template <typename T>
void reserveInHugePages(std::vector<T>& v, size_t n) {
  v.reserve(n);
  preferHugePages(v.data(), v.capacity() * sizeof(T));
}

// A vector of `n` value-initialised elements, its storage advised as huge pages first.
template <typename T>
std::vector<T> vectorInHugePages(size_t n) {
  std::vector<T> v;
  reserveInHugePages(v, n);
  v.resize(n);
  return v;
}

}  // namespace semap

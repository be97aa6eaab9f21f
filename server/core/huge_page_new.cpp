// The program's operator new: allocations of 2 MiB and more start on a 2 MiB boundary, span
// whole 2 MiB pages and are advised as transparent huge pages, so that the kernel backs them
// a huge page per fault.
//
// Why: semap's big arrays (CRF graphs, maps, images, pyramids) are std::vectors. malloc puts a
// large block just past a 4 KiB page boundary, and only its interior 2 MiB pages can be huge;
// the rest, up to 4 MiB per array, is faulted in 4 KiB at a time. A 4 KiB fault costs about
// 9 us in a virtual machine (2.2 ms per MiB, measured on the development VM) against 0.05 ms
// per MiB in huge pages: a 400 k-point `semap crf` took 32 000 faults, most of them there.
//
// Linked into the executables only (the semap_huge_page_new object library), and left out of
// the sanitizer builds, whose own operator new must see every allocation. libstdc++'s other
// forms (new[], nothrow, delete[]) forward to these.
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

#if !defined(SEMAP_SANITIZED)

namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;

void* allocate(std::size_t bytes) {
  if (bytes < kHugePage) return std::malloc(bytes == 0 ? 1 : bytes);
  const std::size_t whole = (bytes + kHugePage - 1) & ~(kHugePage - 1);
  void* p = std::aligned_alloc(kHugePage, whole);
  if (p != nullptr) ::madvise(p, whole, MADV_HUGEPAGE);
  return p;
}

}  // namespace

void* operator new(std::size_t bytes) {
  for (;;) {
    if (void* p = allocate(bytes)) return p;
    const std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

// aligned_alloc's blocks are free()'s too.
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

#endif

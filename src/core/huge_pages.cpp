#include "core/huge_pages.hpp"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace helica {

namespace {
std::uintptr_t round_up(std::uintptr_t v, std::size_t to) { return (v + to - 1) / to * to; }
std::uintptr_t round_down(std::uintptr_t v, std::size_t to) { return v / to * to; }
constexpr std::size_t kSmallPage = 4096;
}  // namespace

namespace huge_pages_detail {

#if defined(__linux__)
void* map_aligned(std::size_t bytes) {
  // Over-map by one huge page and give back the unaligned head and the tail beyond the block.
  const std::size_t length = round_up(bytes, kSmallPage);
  void* raw = mmap(nullptr, length + kHugePageBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) return nullptr;
  const auto begin = reinterpret_cast<std::uintptr_t>(raw);
  const std::uintptr_t aligned = round_up(begin, kHugePageBytes);
  if (aligned > begin) munmap(raw, aligned - begin);
  const std::uintptr_t end = begin + length + kHugePageBytes;
  if (end > aligned + length) munmap(reinterpret_cast<void*>(aligned + length), end - (aligned + length));
  return reinterpret_cast<void*>(aligned);
}

void unmap(void* p, std::size_t bytes) { munmap(p, round_up(bytes, kSmallPage)); }
#else
void* map_aligned(std::size_t bytes) { return ::operator new(bytes, std::align_val_t{kHugePageBytes}, std::nothrow); }
void unmap(void* p, std::size_t) { ::operator delete(p, std::align_val_t{kHugePageBytes}); }
#endif

}  // namespace huge_pages_detail

void advise_huge_pages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const auto begin = round_up(reinterpret_cast<std::uintptr_t>(p), kHugePageBytes);
  const auto end = round_down(reinterpret_cast<std::uintptr_t>(p) + bytes, kHugePageBytes);
  // Advice only: where it is refused (THP disabled) the pages are small, as without it.
  if (end > begin) (void)madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

}  // namespace helica

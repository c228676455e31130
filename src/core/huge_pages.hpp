// Storage for the large arrays a neighbour rebuild allocates again each time, on 2 MB
// boundaries, so that their first touch can fault in transparent huge pages (Linux).
#pragma once

#include <cstddef>
#include <memory>
#include <new>

namespace helica {

inline constexpr std::size_t kHugePageBytes = std::size_t{2} << 20;

namespace huge_pages_detail {
void* map_aligned(std::size_t bytes);         // 2 MB-aligned anonymous mapping, or nullptr
void unmap(void* p, std::size_t bytes);       // of a map_aligned block of `bytes`
}  // namespace huge_pages_detail

// Asks for transparent huge pages on the whole 2 MB pages inside [p, p + bytes) (none where
// the range holds none); call before the range is first touched. Pages outside stay small,
// so nothing past `bytes` becomes resident. A no-op where the system has no such advice.
void advise_huge_pages(void* p, std::size_t bytes);

// An allocator whose blocks of at least 2 MB start on a 2 MB boundary (smaller ones, which
// could hold no whole huge page, come from std::allocator). On this project's 2-core VM a
// 4 KB page fault costs ~9-11 us and a 2 MB one ~0.25 us per 4 KB, and an array that a rebuild
// frees and allocates again is faulted in anew each time: advise_huge_pages on the part about
// to be written makes that ~35-40x cheaper, while the untouched tail of a block stays out of
// memory as with any mapping.
template <class T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr std::size_t kMinBytes = kHugePageBytes;

  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMinBytes) return std::allocator<T>{}.allocate(n);
    void* p = huge_pages_detail::map_aligned(bytes);
    if (p == nullptr) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMinBytes) {
      std::allocator<T>{}.deallocate(p, n);
    } else {
      huge_pages_detail::unmap(p, bytes);
    }
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const {
    return true;
  }
};

}  // namespace helica

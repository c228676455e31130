// The huge-page allocator: large blocks on 2 MB boundaries that behave as ordinary storage
// (values kept through growth, copies and frees), small ones from std::allocator.
#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>
#include <vector>

#include "core/huge_pages.hpp"

namespace helica {
namespace {

using HugeVector = std::vector<double, HugePageAllocator<double>>;

TEST(HugePages, LargeBlocksStartOnTwoMegabyteBoundaries) {
  HugeVector v;
  v.reserve(HugePageAllocator<double>::kMinBytes / sizeof(double) + 3);  // just over the 2 MB floor
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.data()) % kHugePageBytes, 0u);
  advise_huge_pages(v.data(), v.capacity() * sizeof(double));
  v.resize(v.capacity());
  std::iota(v.begin(), v.end(), 0.0);
  EXPECT_EQ(v.back(), static_cast<double>(v.size() - 1));
}

TEST(HugePages, ValuesSurviveGrowthCopiesAndSmallBlocks) {
  HugeVector v;
  for (int k = 0; k < 1200000; ++k) v.push_back(0.5 * k);  // grows through small and large blocks
  HugeVector copy = v;
  ASSERT_EQ(copy.size(), v.size());
  for (std::size_t k = 0; k < v.size(); k += 997) EXPECT_EQ(copy[k], 0.5 * static_cast<double>(k));
  HugeVector small(100, 1.0);  // below the floor: an ordinary allocation
  EXPECT_EQ(small[99], 1.0);
  HugeVector().swap(v);  // freeing a large block
  EXPECT_EQ(v.capacity(), 0u);
  EXPECT_EQ(copy[1199999], 0.5 * 1199999);
}

TEST(HugePages, AdviceOnRangesWithoutWholePagesIsHarmless) {
  std::vector<char> bytes(4096);
  advise_huge_pages(bytes.data(), bytes.size());  // no whole 2 MB page inside: nothing asked
  advise_huge_pages(nullptr, 0);
  bytes[0] = 1;
  EXPECT_EQ(bytes[0], 1);
}

}  // namespace
}  // namespace helica

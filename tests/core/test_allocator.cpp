#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "quadvio/core/allocator.hpp"

namespace quadvio {
namespace {

TEST(Allocator, SettingsTakeEffectOnGlibc) {
#if defined(__GLIBC__)
  // The settings are process-wide; this test binary has no other use for them.
  ASSERT_TRUE(configureAllocatorForSteadyState());
  // 8 MB now come from the heap (glibc's default would mmap them): the mmapped total is unchanged.
  const size_t mmapped_before = mallinfo2().hblkhd;
  auto block = std::make_unique<char[]>(8u << 20);
  block[0] = 1;
  EXPECT_EQ(mallinfo2().hblkhd, mmapped_before);
#else
  EXPECT_FALSE(configureAllocatorForSteadyState());
#endif
}

}  // namespace
}  // namespace quadvio

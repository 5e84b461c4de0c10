#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "quadvio/core/allocator.hpp"

namespace quadvio {
namespace {

// ASan and TSan replace malloc: their mallopt() does nothing and returns 0.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizerMalloc = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitizerMalloc = true;
#else
constexpr bool kSanitizerMalloc = false;
#endif
#else
constexpr bool kSanitizerMalloc = false;
#endif

TEST(Allocator, SettingsTakeEffectOnGlibc) {
  if (kSanitizerMalloc) GTEST_SKIP() << "the sanitizer's allocator replaces glibc's malloc";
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

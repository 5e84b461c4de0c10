#include "quadvio/core/allocator.hpp"

#include <cstdlib>  // defines __GLIBC__ on glibc systems

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace quadvio {

bool configureAllocatorForSteadyState() {
#if defined(__GLIBC__)
  // Setting either threshold also turns off glibc's dynamic adjustment of both, so both are set.
  constexpr int kMmapThresholdBytes = 16 << 20;
  constexpr int kTrimThresholdBytes = 64 << 20;
  return mallopt(M_MMAP_THRESHOLD, kMmapThresholdBytes) == 1 &&
         mallopt(M_TRIM_THRESHOLD, kTrimThresholdBytes) == 1;
#else
  return false;
#endif
}

}  // namespace quadvio

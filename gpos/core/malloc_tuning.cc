#include "gpos/core/malloc_tuning.h"

#include <malloc.h>

namespace gpos {

bool TuneMallocForSteadyState(const MallocTuning& t) {
#if defined(__GLIBC__)
  const int a = mallopt(M_MMAP_THRESHOLD, static_cast<int>(t.mmap_threshold_bytes));
  const int b = mallopt(M_TRIM_THRESHOLD, static_cast<int>(t.trim_threshold_bytes));
  return a == 1 && b == 1;
#else
  (void)t;
  return false;
#endif
}

}  // namespace gpos

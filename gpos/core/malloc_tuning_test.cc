// TuneMallocForSteadyState: a block of a few MiB freed and allocated again, as a frame loop does,
// stops costing page faults once the tuning is on. Its own test binary: mallopt is process-wide.
#include "gpos/core/malloc_tuning.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdlib>
#include <cstring>

namespace gpos {
namespace {

long MinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

// Minor page faults of `rounds` allocate / touch / free cycles of `bytes`.
long FaultsOfFrameLoop(size_t bytes, int rounds) {
  const long before = MinorFaults();
  for (int r = 0; r < rounds; ++r) {
    volatile char* p = static_cast<volatile char*>(std::malloc(bytes));
    for (size_t i = 0; i < bytes; i += 4096) p[i] = static_cast<char>(r);
    std::free(const_cast<char*>(p));
  }
  return MinorFaults() - before;
}

TEST(MallocTuningTest, FreedFrameBuffersAreReusedWithoutPageFaults) {
  constexpr size_t kBytes = 40u << 20;  // above glibc's largest dynamic mmap threshold: always a fresh mmap
  constexpr int kRounds = 10;
  const long pages = static_cast<long>(kBytes / 4096);
  // Untuned: every round maps, faults in and unmaps the block again.
  const long untuned = FaultsOfFrameLoop(kBytes, kRounds);
  EXPECT_GE(untuned, kRounds * pages / 2);
  MallocTuning t;
  t.mmap_threshold_bytes = 32u << 20;
  ASSERT_TRUE(TuneMallocForSteadyState(t));
  // 40 MiB is still above the pinned threshold: raise it for this size to show the reuse.
  t.mmap_threshold_bytes = 64u << 20;
  const bool raised = TuneMallocForSteadyState(t);
  if (!raised) GTEST_SKIP() << "this C library caps M_MMAP_THRESHOLD below 64 MiB";
  FaultsOfFrameLoop(kBytes, 1);  // the first round grows the heap
  const long tuned = FaultsOfFrameLoop(kBytes, kRounds);
  EXPECT_LT(tuned, pages / 4) << "untuned " << untuned;
}

}  // namespace
}  // namespace gpos

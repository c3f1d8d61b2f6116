// gpos/core/malloc_tuning.h: keep the heap's memory in the process instead of handing it back to
// the kernel after every frame.
//
// glibc serves a request above its mmap threshold (128 KiB at start, raised up to 32 MiB as such
// blocks are freed) with a fresh mmap, and gives the top of the heap back (trim) when more than
// twice that is free. A frame loop that allocates and frees the same few megabytes every frame
// (images, blobs, depth buffers) then pays a page fault and a zeroed page for every 4 KiB it
// touches, every frame: 9 M minor faults and 11 % of the CPU time in the kernel for a 7-minute
// `gpos bench scenarios` run (README). With the threshold pinned at the largest value glibc's
// dynamic threshold reaches on its own and the trim threshold far above the working set, freed
// blocks stay in the heap and are reused.
//
//   int main() { gpos::TuneMallocForSteadyState(); ... }   // once, before the threads start
#pragma once

#include <cstddef>

namespace gpos {

struct MallocTuning {
  size_t mmap_threshold_bytes = 32u << 20;  // glibc's dynamic ceiling on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX)
  size_t trim_threshold_bytes = 512u << 20;
};

// Applies the tuning with mallopt; false if the C library refused a setting (then nothing is
// promised, the program runs as before).
bool TuneMallocForSteadyState(const MallocTuning& t = {});

}  // namespace gpos

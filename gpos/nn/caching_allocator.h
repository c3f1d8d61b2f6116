// gpos/nn/caching_allocator.h: a caching CPU allocator for LibTorch training.
//
// LibTorch's default CPU allocator hands every tensor to malloc. glibc serves allocations above
// 32 MiB (a 16 x 3 x 480 x 640 float batch is 59 MiB, and so are the stem's activations and their
// gradients) with a fresh mmap and returns them with munmap on free, so every training step
// faults in and zeroes the same gigabyte again: the detector trainer spent a third of its CPU
// time in the kernel (stime 864 s of 2487 s, 130 000 page faults a second). This allocator keeps
// freed blocks of 1 MiB and more (sizes rounded up to whole MiB) and gives them back for the next
// request of the same rounded size; smaller requests go to the default allocator unchanged.
// Results are unchanged (addresses do not enter any computation); only the speed and the memory
// held between steps (at most `max_cached_bytes`) differ.
//
//   gpos::nn::InstallCachingCpuAllocator(4ull << 30);   // once, before training
//   ... train ...
//   gpos::nn::CachingCpuAllocatorStats s = gpos::nn::GetCachingCpuAllocatorStats();
#pragma once

#include <cstddef>
#include <cstdint>

namespace gpos::nn {

struct CachingCpuAllocatorStats {
  bool installed = false;
  int64_t hits = 0;          // large requests served from the cache
  int64_t misses = 0;        // large requests that went to the system
  int64_t cached_bytes = 0;  // held in the cache now, free for reuse
  int64_t max_cached_bytes = 0;
};

// Makes the caching allocator LibTorch's CPU allocator for the rest of the process. The first
// call installs it; later calls only change the cap (a lower cap frees cached blocks above it).
// Tensors allocated before keep their own deleter, so this is safe at any time.
void InstallCachingCpuAllocator(size_t max_cached_bytes);

// Frees every cached block (the memory goes back to the system).
void ReleaseCachedCpuBlocks();

CachingCpuAllocatorStats GetCachingCpuAllocatorStats();

}  // namespace gpos::nn

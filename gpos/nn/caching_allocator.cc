#include "gpos/nn/caching_allocator.h"

#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>
#include <c10/core/impl/alloc_cpu.h>

#include <map>
#include <mutex>
#include <unordered_map>
#include <vector>

namespace gpos::nn {
namespace {

constexpr size_t kMiB = size_t{1} << 20;
constexpr size_t kMinCachedBytes = kMiB;  // below: glibc's own free lists serve these well

class CachingCpuAllocator final : public c10::Allocator {
 public:
  c10::DataPtr allocate(size_t n) const override {
    if (n < kMinCachedBytes) return c10::GetDefaultCPUAllocator()->allocate(n);
    const size_t bytes = (n + kMiB - 1) / kMiB * kMiB;
    void* p = nullptr;
    {
      std::lock_guard<std::mutex> lock(mu_);
      auto it = free_.find(bytes);
      if (it != free_.end()) {
        p = it->second;
        free_.erase(it);
        cached_ -= static_cast<int64_t>(bytes);
        ++hits_;
        live_[p] = bytes;  // a hit takes the lock once
      } else {
        ++misses_;
      }
    }
    if (p == nullptr) {
      try {
        p = c10::alloc_cpu(bytes);
      } catch (const c10::Error&) {
        Trim(0);  // the cache may hold what the system now lacks
        p = c10::alloc_cpu(bytes);
      }
      std::lock_guard<std::mutex> lock(mu_);
      live_[p] = bytes;
    }
    // Context == data, as raw_allocate() / raw_deallocate() (used by some ATen kernels) require.
    return {p, p, &CachingCpuAllocator::Free, c10::Device(c10::DeviceType::CPU)};
  }

  // Also frees the default allocator's small blocks that raw_allocate() handed out through us.
  c10::DeleterFnPtr raw_deleter() const override { return &CachingCpuAllocator::Free; }

  static void Free(void* p) { Instance().Put(p); }

  void Put(void* p) const {
    {
      std::lock_guard<std::mutex> lock(mu_);
      auto it = live_.find(p);
      if (it != live_.end()) {
        const size_t bytes = it->second;
        live_.erase(it);
        if (cached_ + static_cast<int64_t>(bytes) <= max_cached_) {
          free_.emplace(bytes, p);
          cached_ += static_cast<int64_t>(bytes);
          return;
        }
      }
    }
    c10::free_cpu(p);  // over the cap, or a small block of the default allocator
  }

  // Frees cached blocks, largest first, until at most `keep` bytes are cached.
  void Trim(int64_t keep) const {
    std::vector<void*> out;
    {
      std::lock_guard<std::mutex> lock(mu_);
      while (cached_ > keep && !free_.empty()) {
        auto it = std::prev(free_.end());
        cached_ -= static_cast<int64_t>(it->first);
        out.push_back(it->second);
        free_.erase(it);
      }
    }
    for (void* p : out) c10::free_cpu(p);
  }

  void SetCap(int64_t cap) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      max_cached_ = cap;
    }
    Trim(cap);
  }

  CachingCpuAllocatorStats Stats() const {
    std::lock_guard<std::mutex> lock(mu_);
    return {true, hits_, misses_, cached_, max_cached_};
  }

  // Never destroyed: tensors freed during static destruction still find it.
  static CachingCpuAllocator& Instance() {
    static auto* a = new CachingCpuAllocator();
    return *a;
  }

 private:
  CachingCpuAllocator() = default;

  mutable std::mutex mu_;
  mutable std::multimap<size_t, void*> free_;       // cached blocks by rounded size
  mutable std::unordered_map<void*, size_t> live_;  // large blocks in use, with their rounded size
  mutable int64_t cached_ = 0, hits_ = 0, misses_ = 0;
  int64_t max_cached_ = 0;
};

std::mutex g_install_mu;
bool g_installed = false;

}  // namespace

void InstallCachingCpuAllocator(size_t max_cached_bytes) {
  std::lock_guard<std::mutex> lock(g_install_mu);
  CachingCpuAllocator& a = CachingCpuAllocator::Instance();
  a.SetCap(static_cast<int64_t>(max_cached_bytes));
  if (!g_installed) {
    c10::SetCPUAllocator(&a, /*priority=*/1);
    g_installed = true;
  }
}

void ReleaseCachedCpuBlocks() { CachingCpuAllocator::Instance().Trim(0); }

CachingCpuAllocatorStats GetCachingCpuAllocatorStats() {
  std::lock_guard<std::mutex> lock(g_install_mu);
  if (!g_installed) return {};
  return CachingCpuAllocator::Instance().Stats();
}

}  // namespace gpos::nn

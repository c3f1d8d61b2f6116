#include "gpos/nn/caching_allocator.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace gpos::nn {
namespace {

// One forward + backward pass of a small conv net at a fixed seed, on one thread: its loss and
// gradient, to compare bit for bit with and without the caching allocator.
std::pair<torch::Tensor, torch::Tensor> ConvStep() {
  torch::manual_seed(7);
  torch::nn::Sequential net(torch::nn::Conv2d(torch::nn::Conv2dOptions(3, 16, 3).padding(1)), torch::nn::ReLU(),
                            torch::nn::Conv2d(torch::nn::Conv2dOptions(16, 8, 3).stride(2).padding(1)));
  torch::Tensor x = torch::randn({4, 3, 128, 160});  // its activations (5 MiB) are cached sizes
  torch::Tensor loss = net->forward(x).pow(2).mean();
  loss.backward();
  return {loss.detach().clone(), net->parameters()[0].grad().clone()};
}

// One process-wide allocator: the cases run in order in this executable.
TEST(CachingCpuAllocatorTest, NotInstalledUntilAsked) {
  EXPECT_FALSE(GetCachingCpuAllocatorStats().installed);
}

TEST(CachingCpuAllocatorTest, ReusesFreedLargeBlocksAndLeavesResultsUnchanged) {
  torch::set_num_threads(1);
  const auto [loss_before, grad_before] = ConvStep();

  InstallCachingCpuAllocator(size_t{256} << 20);
  CachingCpuAllocatorStats s0 = GetCachingCpuAllocatorStats();
  ASSERT_TRUE(s0.installed);
  EXPECT_EQ(s0.max_cached_bytes, int64_t{256} << 20);

  const void* first = nullptr;
  {
    torch::Tensor t = torch::empty({5 << 20}, torch::kFloat);  // 20 MiB
    first = t.data_ptr();
  }
  CachingCpuAllocatorStats s1 = GetCachingCpuAllocatorStats();
  EXPECT_EQ(s1.misses, s0.misses + 1);
  EXPECT_EQ(s1.cached_bytes, s0.cached_bytes + (int64_t{20} << 20));  // freed into the cache
  {
    torch::Tensor t = torch::empty({5 << 20}, torch::kFloat);
    EXPECT_EQ(t.data_ptr(), first);  // the same block again
    t.fill_(1.0f);
    EXPECT_EQ(t.sum().item<double>(), double(5 << 20));
  }
  CachingCpuAllocatorStats s2 = GetCachingCpuAllocatorStats();
  EXPECT_EQ(s2.hits, s1.hits + 1);
  EXPECT_EQ(s2.misses, s1.misses);

  // Small tensors are the default allocator's: the counters do not move.
  { torch::Tensor small = torch::ones({1000}); }
  EXPECT_EQ(GetCachingCpuAllocatorStats().hits, s2.hits);
  EXPECT_EQ(GetCachingCpuAllocatorStats().misses, s2.misses);

  // The same computation gives the same bits, and repeating it is served from the cache.
  const auto [loss_after, grad_after] = ConvStep();
  EXPECT_TRUE(torch::equal(loss_before, loss_after));
  EXPECT_TRUE(torch::equal(grad_before, grad_after));
  const int64_t hits = GetCachingCpuAllocatorStats().hits;
  ConvStep();
  EXPECT_GT(GetCachingCpuAllocatorStats().hits, hits);
}

TEST(CachingCpuAllocatorTest, CapBoundsWhatIsKeptAndReleaseEmptiesIt) {
  InstallCachingCpuAllocator(size_t{8} << 20);  // a lower cap trims at once
  EXPECT_LE(GetCachingCpuAllocatorStats().cached_bytes, int64_t{8} << 20);
  {
    torch::Tensor a = torch::empty({int64_t{3} << 20}, torch::kByte);  // 3 MiB
    torch::Tensor b = torch::empty({int64_t{7} << 20}, torch::kByte);  // 7 MiB: over the cap with a
    torch::Tensor c = torch::empty({(int64_t{2} << 20) + 1}, torch::kByte);  // rounded up to 3 MiB
  }
  CachingCpuAllocatorStats s = GetCachingCpuAllocatorStats();
  EXPECT_LE(s.cached_bytes, int64_t{8} << 20);
  EXPECT_GT(s.cached_bytes, 0);
  EXPECT_EQ(s.cached_bytes % (int64_t{1} << 20), 0);

  ReleaseCachedCpuBlocks();
  EXPECT_EQ(GetCachingCpuAllocatorStats().cached_bytes, 0);
  InstallCachingCpuAllocator(0);  // nothing is kept: every large block goes back at once
  { torch::Tensor t = torch::empty({int64_t{4} << 20}, torch::kByte); }
  EXPECT_EQ(GetCachingCpuAllocatorStats().cached_bytes, 0);
}

}  // namespace
}  // namespace gpos::nn

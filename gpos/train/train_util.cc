// gpos/train/train_util.cc: see the header.
#include "gpos/train/train_util.h"

namespace gpos::train {

uint64_t MixSeed(uint64_t a, uint64_t b) {
  uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull + (a << 6) + (a >> 2));
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  return x;
}

void CopyWeights(torch::nn::Module& src, torch::nn::Module& dst) {
  torch::NoGradGuard no_grad;
  auto p = src.named_parameters();
  for (auto& d : dst.named_parameters()) d.value().copy_(p[d.key()]);
  auto b = src.named_buffers();
  for (auto& d : dst.named_buffers()) d.value().copy_(b[d.key()]);
}

}  // namespace gpos::train

// gpos/train/train_util.h: what every training loop shares — the seed mixer behind reproducible
// data order and augmentation, the JSON-lines training log, and copying weights between two
// networks of the same architecture (fine-tuning from --init).
#pragma once

#include <torch/torch.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "gpos/core/json.h"

namespace gpos::train {

// The most freed tensor memory a trainer keeps for reuse (nn::InstallCachingCpuAllocator): above
// one training step's working set at the shipped recipes' batch sizes.
inline constexpr size_t kTrainingCpuCacheBytes = size_t{4} << 30;

// A 64-bit mix of two values (splitmix-style): per-(seed, epoch, index) RNG seeds.
uint64_t MixSeed(uint64_t a, uint64_t b);

// Appends one JSON object per line and flushes it, so a killed run keeps its log.
class JsonlLog {
 public:
  explicit JsonlLog(const std::string& path) : out_(path, std::ios::app) {}
  bool ok() const { return static_cast<bool>(out_); }
  void Write(const Json& j) {
    out_ << j.dump() << "\n";
    out_.flush();
  }

 private:
  std::ofstream out_;
};

// The learning rate of every trainer: linear warm-up from 0.1 x peak over `warmup` steps, then
// cosine decay to 0.02 x peak at `total` steps.
struct WarmupCosineSchedule {
  double peak = 1e-3;
  int64_t warmup = 1, total = 1;
  // warmup = max(1, warmup_frac * total).
  static WarmupCosineSchedule Make(double peak, int64_t total_steps, double warmup_frac);
  double At(int64_t step) const;
};

// Copies every parameter and buffer of `src` into the same-named one of `dst` (same architecture):
// CopyMatchingWeights, and a tensor of `dst` that `src` lacks throws.
void CopyWeights(torch::nn::Module& src, torch::nn::Module& dst);
// The same for the parameters and buffers `src` has (same name; a shape mismatch throws); returns
// the names of those `dst` has and `src` does not, left as they were.
std::vector<std::string> CopyMatchingWeights(torch::nn::Module& src, torch::nn::Module& dst);

}  // namespace gpos::train
